"""An OpenNI skeleton tracker on ROS ``/tf`` as a skeleton source (DESIGN section 4 frames).

``openni_tracker`` broadcasts one transform per joint and tracked user, from
``openni_depth_frame`` to ``<joint>_<user>`` (``head_1``, ``left_shoulder_2``,
...), each joint in its own message. :class:`OpenNiTfSource` gathers one
user's 15 joints into a frame (complete when every joint has come, or when a
joint comes again) and hands out frames of one user: the nearest (smallest
depth of the torso; the current one stays unless another is nearer by
``switch_margin_m``), or the one chosen with :meth:`OpenNiTfSource.select_user`.

Axes: ``openni_depth_frame`` is a ROS body frame (x along the optical axis,
y to the sensor's left, z up); the project's camera space is the Kinect SDK's
(x to the sensor's left, y up, z along the optical axis), so
``camera = (y, z, x)``. ``mirrored=True`` is for a tracker run with OpenNI's
mirror mode on: its lateral axis and its left and right are swapped back.

Times: a frame's ``t`` is on the engine's clock, from the transform's stamp
(ROS wall time) shifted by (engine clock - wall clock). A stamp more than
``max_skew_s`` off the arrival time (unsynchronised clocks) is replaced by the
arrival time and counted in ``skewed``.
"""

from __future__ import annotations

import queue
import threading
import time
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field
from typing import Any

from app.errors import InvalidInputError
from app.skeleton import JOINT_NAMES
from app.vision.sources import Received

PARENT_FRAME = "openni_depth_frame"
_MIRROR = {n: n.replace("left_", "@").replace("right_", "left_").replace("@", "right_") for n in JOINT_NAMES}


@dataclass(frozen=True)
class TrackedUser:
    """A user the tracker reports."""

    user: int
    """OpenNI's user number (the ``_N`` of the frame names)."""
    depth_m: float
    """Distance of the torso along the optical axis [m]."""
    last_seen: float
    """time.monotonic() [s] of the user's last complete frame."""


@dataclass
class _Partial:
    joints: dict[str, list[float]] = field(default_factory=dict)  # name -> [x, y, z] camera space [m]
    stamp: float = 0.0  # newest transform stamp [s, ROS wall time]


class OpenNiTfSource:
    """Subscribes ``/tf``; ``poll`` gives the chosen user's frames as :class:`Received` items."""

    def __init__(
        self,
        clock: Callable[[], float] = time.monotonic,
        parent_frame: str = PARENT_FRAME,
        mirrored: bool = False,
        user_timeout_s: float = 0.5,
        switch_margin_m: float = 0.3,
        max_skew_s: float = 0.5,
        max_queue: int = 300,
        topic: str = "/tf",
    ):
        import rospy
        from tf2_msgs.msg import TFMessage

        self.clock, self.parent_frame, self.mirrored = clock, parent_frame.lstrip("/"), mirrored
        self.user_timeout_s, self.max_skew_s = user_timeout_s, max_skew_s
        self.switch_margin_m = switch_margin_m  # [m] nearer by this much before the nearest takes over
        self.received = 0  # transforms heard
        self.ignored = 0  # transforms not from the tracker (other parents, other names)
        self.dropped = 0  # frames lost to a full queue
        self.oversized = 0  # never: a transform has a fixed size (counted like the network sources)
        self.skewed = 0  # frames whose stamp was too far from their arrival
        self.frames = 0  # complete frames of any user
        self.chosen: int | None = None
        self._pinned: int | None = None
        self._users: dict[int, TrackedUser] = {}
        self._partial: dict[int, _Partial] = {}
        self._lock = threading.Lock()
        self._queue: queue.Queue[Received] = queue.Queue(maxsize=max_queue)
        self._closed = threading.Event()
        self._sub = rospy.Subscriber(topic, TFMessage, self._on_tf, queue_size=100, tcp_nodelay=True)

    # --- users ---------------------------------------------------------------------------

    def users(self) -> list[TrackedUser]:
        """Users seen within ``user_timeout_s``, nearest first."""
        now = time.monotonic()
        with self._lock:
            live = [u for u in self._users.values() if now - u.last_seen <= self.user_timeout_s]
        return sorted(live, key=lambda u: u.depth_m)

    @property
    def pinned(self) -> bool:
        """The operator chose the user (else the nearest is followed)."""
        return self._pinned is not None

    def select_user(self, user: int | None) -> None:
        """Follow OpenNI user ``user`` from now on; None: the nearest user again."""
        if user is not None and (not isinstance(user, int) or user < 1):
            raise InvalidInputError(f"an OpenNI user number is an integer >= 1; got {user!r}")
        with self._lock:
            self._pinned = user
            self.chosen = user

    # --- receiving -----------------------------------------------------------------------

    def _on_tf(self, msg: Any) -> None:  # a tf2_msgs TFMessage
        for tf in msg.transforms:
            self.received += 1
            parsed = self._parse(tf)
            if parsed is None:
                self.ignored += 1
                continue
            self._add(*parsed)

    def _parse(self, tf: Any) -> tuple[int, str, list[float], float] | None:
        if tf.header.frame_id.lstrip("/") != self.parent_frame:
            return None
        name, _, number = tf.child_frame_id.lstrip("/").rpartition("_")
        if name not in _MIRROR or not number.isdigit() or int(number) < 1:
            return None
        p = tf.transform.translation
        x_left = -p.y if self.mirrored else p.y
        joint = _MIRROR[name] if self.mirrored else name
        return int(number), joint, [x_left, p.z, p.x], tf.header.stamp.to_sec()

    def _add(self, user: int, joint: str, xyz: list[float], stamp: float) -> None:
        with self._lock:
            part = self._partial.setdefault(user, _Partial())
            if joint in part.joints:  # a new round began before the last was complete: start over
                part.joints.clear()
            part.joints[joint] = xyz
            part.stamp = max(part.stamp, stamp)
            if len(part.joints) < len(JOINT_NAMES):
                return
            joints, stamp = dict(part.joints), part.stamp
            part.joints.clear()
            self.frames += 1
            now = time.monotonic()
            self._users[user] = TrackedUser(user, float(joints["torso"][2]), now)
            if user != self._choose(now):
                return
        self._emit(user, joints, stamp)

    def _choose(self, now: float) -> int | None:
        """The user to follow (lock held): the pinned one, else the nearest.

        The current user is kept unless gone or another is nearer by more than
        ``switch_margin_m``, so that two people side by side do not swap frame by frame.
        """
        if self._pinned is not None:
            return self._pinned
        live = [u for u in self._users.values() if now - u.last_seen <= self.user_timeout_s]
        if not live:
            self.chosen = None
            return None
        nearest = min(live, key=lambda u: u.depth_m)
        current = next((u for u in live if u.user == self.chosen), None)
        if current is None or nearest.depth_m < current.depth_m - self.switch_margin_m:
            self.chosen = nearest.user
        return self.chosen

    def _emit(self, user: int, joints: dict[str, list[float]], stamp: float) -> None:
        wall, engine = time.time(), self.clock()
        age = wall - stamp
        if abs(age) > self.max_skew_s:
            self.skewed += 1
            age = 0.0
        frame = {
            "t": engine - age,
            "frame": "camera",
            "units": "m",
            "joints": joints,
            "user": user,
            "stamp": stamp,
        }
        try:
            self._queue.put_nowait(Received(frame, engine))
        except queue.Full:
            self.dropped += 1

    # --- the source interface ------------------------------------------------------------

    def poll(self, timeout: float = 0.0) -> list[Received]:
        """Frames received so far, waiting up to ``timeout`` [s] for the first."""
        out: list[Received] = []
        try:
            out.append(self._queue.get(timeout=timeout) if timeout > 0 else self._queue.get_nowait())
        except queue.Empty:
            return out
        while True:
            try:
                out.append(self._queue.get_nowait())
            except queue.Empty:
                return out

    def __iter__(self) -> Iterator[Received]:
        while not (self._closed.is_set() and self._queue.empty()):
            yield from self.poll(0.05)

    def close(self) -> None:
        self._closed.set()
        self._sub.unregister()
