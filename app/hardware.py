"""The robot and the skeleton tracker of an app run: simulated, or real over ROS and the network.

``python -m app run --robot sim|ros --tracker sim|ros|udp:PORT|ws:PORT|file:PATH``.
:class:`Hardware` builds the real parts once (one ROS node per process) and
hands them to every episode of the run (``baxter`` is a function giving the
robot's model, loaded only once ROS and the master have answered); ``None`` where the simulation stays
(the live runner then builds a simulated Baxter or a simulated user per
episode, as before). Without ROS installed, ``--robot ros`` or ``--tracker
ros`` fails at once with what to install.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

from app.clock import Clock
from app.engine.tracked_person import TrackedPerson
from app.errors import InvalidInputError
from app.vision.live_tracker import LiveTracker, open_tracker, parse_tracker

ROBOTS = ("sim", "ros")


@dataclass(frozen=True)
class HardwareStatus:
    """What the operator sees of the real parts, now."""

    robot: str
    """"sim" or "ros"."""
    tracker: str
    """"sim", "ros", "udp", "ws" or "file"."""
    robot_fault: str = ""
    """Why the real robot must not move now ("" when it may)."""
    users: tuple[int, ...] = ()
    """OpenNI users the ROS tracker sees, nearest first."""
    chosen: int | None = None
    """The user followed (None: none yet)."""
    pinned: bool = False
    """The operator chose that user (else: the nearest)."""
    frames: int = 0
    """Frames the tracker delivered so far."""


class Hardware:
    def __init__(
        self,
        robot: str = "sim",
        tracker: str = "sim",
        *,
        baxter: Callable[[], object] | None = None,
        clock: Clock,
        ros_master_uri: str | None = None,
        ros_ip: str | None = None,
    ):
        if robot not in ROBOTS:
            raise InvalidInputError(f"unknown --robot {robot!r} (valid: {', '.join(ROBOTS)})")
        choice = parse_tracker(tracker)
        self.robot_kind, self.tracker_kind = robot, choice.kind
        self.robot = None
        self.tracker: LiveTracker | None = None
        self.ros = None
        if robot == "ros" or choice.kind == "ros":
            from app.ros.install import require_ros

            require_ros()
            from app.ros.settings import RosSettings, init_node

            self.ros = RosSettings.from_env(ros_master_uri, ros_ip)
            init_node(self.ros)
        try:
            if choice.kind == "ros":
                from app.ros.tracker import OpenNiTfSource

                self.tracker = LiveTracker(OpenNiTfSource(clock.now), clock.now, engine_time=True)
            elif choice.kind != "sim":
                self.tracker = open_tracker(choice, clock.now)
            if robot == "ros":
                from app.ros.robot_side import RosBaxter

                assert baxter is not None, "a real robot needs its model"
                self.robot = RosBaxter(baxter(), clock, self.ros)  # type: ignore[arg-type]
        except BaseException:
            self.close()
            raise

    def status(self) -> HardwareStatus:
        fault = None if self.robot is None else self.robot.fault()
        src = None if self.tracker is None else self.tracker.source
        users = tuple(u.user for u in src.users()) if hasattr(src, "users") else ()
        return HardwareStatus(
            self.robot_kind,
            self.tracker_kind,
            "" if fault is None else fault.message,
            users,
            getattr(src, "chosen", None),
            bool(getattr(src, "pinned", False)),
            getattr(src, "frames", getattr(src, "received", 0)),
        )

    def select_user(self, user: int | None) -> None:
        """Follow OpenNI user ``user`` (None or 0: the nearest); only a ROS tracker has users."""
        src = None if self.tracker is None else self.tracker.source
        if not hasattr(src, "select_user"):
            raise InvalidInputError(f"the {self.tracker_kind} tracker has no users to choose from (only ros)")
        src.select_user(user or None)  # type: ignore[union-attr]

    def describe(self) -> str:
        where = f" (ROS master {self.ros.master_uri})" if self.ros is not None else ""
        return f"robot: {self.robot_kind}, tracker: {self.tracker_kind}{where}"

    def screens(self) -> list:
        """Screens besides the app's own: Baxter's head display with a real robot."""
        return [] if self.robot is None else [self.robot.show_prompt]

    def robot_side(self):
        """The real robot for a new episode, or None (simulated)."""
        if self.robot is not None:
            self.robot.new_episode()
        return self.robot

    def person(self) -> TrackedPerson | None:
        """The real person's side for a new episode, or None (the simulated user)."""
        return None if self.tracker is None else TrackedPerson(self.tracker, self.screens())

    def close(self) -> None:
        if self.robot is not None:
            self.robot.close()
        if self.tracker is not None:
            self.tracker.close()
