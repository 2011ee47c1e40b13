"""Baxter's SDK topics, one interface per robot concern (as ``baxter_interface`` does).

Each class owns its topics, its timeout and its stopped state as values:

- :class:`JointStates`: ``/robot/joint_states`` (sensor_msgs/JointState, ~100 Hz);
  quiet for longer than ``timeout_s`` means the robot is not heard.
- :class:`Limb`: ``/robot/limb/<arm>/joint_command`` (baxter_core_msgs/JointCommand,
  position mode). Baxter leaves position mode ~0.2 s after the last command, so a
  commander sends at ~100 Hz. Bad commands (NaN, wrong size) never leave here.
- :class:`RobotEnable`: ``/robot/state`` (AssemblyState) and ``/robot/set_super_enable``
  (std_msgs/Bool); :meth:`RobotEnable.fault` says why the robot cannot move, if it cannot.
- :class:`HeadDisplay`: ``/robot/xdisplay`` (sensor_msgs/Image, 1024 x 600, bgr8).
"""

from __future__ import annotations

import threading
import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

from app.arms import ARM_JOINT_SUFFIXES, check_arm
from app.errors import InvalidInputError
from app.ros.messages import baxter_msgs

JOINT_STATES = "/robot/joint_states"
ROBOT_STATE = "/robot/state"
SUPER_ENABLE = "/robot/set_super_enable"
XDISPLAY = "/robot/xdisplay"
DISPLAY_SIZE = (1024, 600)  # [px] width, height of Baxter's head screen


def command_topic(arm: str) -> str:
    return f"/robot/limb/{check_arm(arm)}/joint_command"


def arm_joint_names(arm: str) -> tuple[str, ...]:
    return tuple(f"{check_arm(arm)}_{s}" for s in ARM_JOINT_SUFFIXES)


@dataclass(frozen=True)
class JointSample:
    """The latest joint state heard."""

    positions: dict[str, float]
    """joint name -> position [rad]."""
    velocities: dict[str, float]
    """joint name -> velocity [rad/s] (empty when the robot sends none)."""
    t_received: float
    """time.monotonic() [s] at arrival."""
    seq: int
    """Messages received so far (1 for the first)."""


class JointStates:
    """Subscriber of ``/robot/joint_states`` with the latest sample and a quiet timeout."""

    def __init__(self, timeout_s: float = 0.5) -> None:
        import rospy
        from sensor_msgs.msg import JointState

        self.timeout_s = timeout_s
        self.latest: JointSample | None = None
        self._count = 0
        self._positions: dict[str, float] = {}  # merged over messages: a message may carry some joints only
        self._velocities: dict[str, float] = {}
        self._listeners: list[Callable[[JointSample], None]] = []
        self._sub = rospy.Subscriber(JOINT_STATES, JointState, self._on_msg, queue_size=10, tcp_nodelay=True)

    def _on_msg(self, msg: Any) -> None:
        self._count += 1
        if len(msg.position) != len(msg.name):
            return  # malformed: ignored (counted as heard, never used)
        self._positions.update(zip(msg.name, msg.position, strict=True))
        if len(msg.velocity) == len(msg.name):
            self._velocities.update(zip(msg.name, msg.velocity, strict=True))
        self.latest = JointSample(
            dict(self._positions), dict(self._velocities), time.monotonic(), self._count
        )
        for listener in self._listeners:
            listener(self.latest)

    def add_listener(self, callback: Callable[[JointSample], None]) -> None:
        """``callback(JointSample)`` on every message (on rospy's thread: keep it short)."""
        self._listeners.append(callback)

    def arm(self, arm: str) -> np.ndarray | None:
        """(7,) positions [rad] of an arm, None until every one of its joints has been heard."""
        s = self.latest
        if s is None:
            return None
        try:
            return np.array([s.positions[n] for n in arm_joint_names(arm)], dtype=float)
        except KeyError:
            return None

    def quiet_for(self, now: float | None = None) -> float:
        """Seconds since the last message (inf before the first)."""
        s = self.latest
        return float("inf") if s is None else (time.monotonic() if now is None else now) - s.t_received

    def fault(self) -> tuple[str, str] | None:
        """(kind, words) when the joint states are not being heard, else None."""
        if self.latest is None:
            return "no_joint_states", f"no joint states on {JOINT_STATES} yet"
        quiet = self.quiet_for()
        if quiet > self.timeout_s:
            return (
                "joint_states_quiet",
                f"the joint states on {JOINT_STATES} went quiet ({quiet * 1e3:.0f} ms)",
            )
        return None

    def close(self) -> None:
        self._sub.unregister()


class Limb:
    """Position commands to one arm; ``stopped`` once :meth:`stop` held it where it was."""

    def __init__(self, arm: str) -> None:
        import rospy

        m = baxter_msgs()
        self.arm = check_arm(arm)
        self.names = list(arm_joint_names(arm))
        self._msg_type = m.JointCommand
        self._pub = rospy.Publisher(command_topic(arm), m.JointCommand, queue_size=1, tcp_nodelay=True)
        self.sent = 0
        self.last_command: np.ndarray | None = None

    def command_positions(self, q: np.ndarray) -> None:
        """Send one position-mode command (7 joint angles [rad])."""
        q = np.asarray(q, dtype=float)
        if q.shape != (7,) or not np.all(np.isfinite(q)):
            raise InvalidInputError(f"a {self.arm} arm command needs 7 finite joint angles; got {q!r}")
        self._pub.publish(
            self._msg_type(mode=self._msg_type.POSITION_MODE, command=q.tolist(), names=self.names)
        )
        self.sent += 1
        self.last_command = q

    def close(self) -> None:
        self._pub.unregister()


@dataclass(frozen=True)
class AssemblyStatus:
    """The robot's state from ``/robot/state``."""

    enabled: bool
    stopped: bool
    """The e-stop is asserted."""
    error: bool
    estop_button: int
    estop_source: int
    t_received: float
    """time.monotonic() [s] at arrival."""

    def fault(self) -> tuple[str, str] | None:
        """(kind, words) when this state forbids motion, else None."""
        if self.stopped:
            button = {1: "the e-stop button is pressed", 3: "the e-stop was released but not reset"}
            source = {3: "a joint fault", 4: "a lapse of the brain heartbeat", 2: "an unknown source"}
            words = (
                button.get(self.estop_button)
                or f"e-stop asserted by {source.get(self.estop_source, 'the robot')}"
            )
            return "estop", words
        if self.error:
            return "robot_error", "the robot reports an error"
        if not self.enabled:
            return "disabled", "the robot is disabled"
        return None


class RobotEnable:
    """``/robot/state`` and ``/robot/set_super_enable``."""

    def __init__(self, timeout_s: float = 2.0) -> None:
        import rospy
        from std_msgs.msg import Bool

        m = baxter_msgs()
        self.timeout_s = timeout_s
        self.status: AssemblyStatus | None = None
        self._changed = threading.Condition()
        self._bool = Bool
        self._pub = rospy.Publisher(SUPER_ENABLE, Bool, queue_size=10, latch=False)
        self._sub = rospy.Subscriber(ROBOT_STATE, m.AssemblyState, self._on_msg, queue_size=10)

    def _on_msg(self, msg: Any) -> None:
        s = AssemblyStatus(
            bool(msg.enabled),
            bool(msg.stopped),
            bool(msg.error),
            int(msg.estop_button),
            int(msg.estop_source),
            time.monotonic(),
        )
        with self._changed:
            self.status = s
            self._changed.notify_all()

    def wait_for(
        self, predicate: Callable[[AssemblyStatus], bool], timeout_s: float
    ) -> AssemblyStatus | None:
        """The first status for which ``predicate(status)`` holds, or None after ``timeout_s``."""
        deadline = time.monotonic() + timeout_s
        with self._changed:
            while self.status is None or not predicate(self.status):
                left = deadline - time.monotonic()
                if left <= 0:
                    return None
                self._changed.wait(left)
            return self.status

    def enable(self, timeout_s: float = 5.0) -> AssemblyStatus:
        """Ask the robot to enable; returns the enabled state or raises with why it is not."""
        if self.wait_for(lambda s: True, timeout_s) is None:
            raise InvalidInputError(
                f"no robot state on {ROBOT_STATE} within {timeout_s:.0f} s: is the SDK running?"
            )
        fault = self.status.fault() if self.status is not None and self.status.stopped else None
        if fault is not None:  # a stopped state always says why
            raise InvalidInputError(f"cannot enable the robot: {fault[1]}")
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            self._pub.publish(self._bool(True))
            s = self.wait_for(lambda s: s.enabled, 0.2)
            if s is not None:
                return s
        f = None if self.status is None else self.status.fault()
        raise InvalidInputError(
            f"the robot did not enable within {timeout_s:.0f} s" + (f": {f[1]}" if f else "")
        )

    def disable(self) -> None:
        self._pub.publish(self._bool(False))

    def fault(self) -> tuple[str, str] | None:
        s = self.status
        if s is None:
            return "no_state", f"no robot state on {ROBOT_STATE}"
        quiet = time.monotonic() - s.t_received
        if quiet > self.timeout_s:
            return "state_quiet", f"the robot state on {ROBOT_STATE} went quiet ({quiet:.1f} s)"
        return s.fault()

    def close(self) -> None:
        self._sub.unregister()
        self._pub.unregister()


class HeadDisplay:
    """Images on Baxter's head screen."""

    def __init__(self) -> None:
        import rospy
        from sensor_msgs.msg import Image

        self._image = Image
        # Latched: a display that (re)connects later still gets the current prompt.
        self._pub = rospy.Publisher(XDISPLAY, Image, queue_size=1, latch=True)
        self.shown = 0

    def show_rgb(self, rgb: np.ndarray) -> None:
        """Show a (600, 1024, 3) uint8 RGB image."""
        w, h = DISPLAY_SIZE
        if rgb.shape != (h, w, 3) or rgb.dtype != np.uint8:
            raise InvalidInputError(
                f"Baxter's screen takes ({h}, {w}, 3) uint8 images; got {rgb.shape} {rgb.dtype}"
            )
        bgr = np.ascontiguousarray(rgb[:, :, ::-1])
        msg = self._image(height=h, width=w, encoding="bgr8", is_bigendian=0, step=3 * w, data=bgr.tobytes())
        self._pub.publish(msg)
        self.shown += 1

    def close(self) -> None:
        self._pub.unregister()
