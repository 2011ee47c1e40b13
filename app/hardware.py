"""The real parts of an app run: a Baxter over ROS 1 and an OpenNI tracker on ROS ``/tf``.

``python -m app run --robot ros`` and/or ``--tracker ros`` (``--source ros``).
:class:`Hardware` starts this process's ROS node once (one per process),
builds the real parts once and hands them to every episode of the run: the
robot as the engine's ``RobotSide`` and Baxter's head screen, the tracker as a
live source for the session's :class:`~app.session.sources.TrackerSide`.
Without ROS installed it fails at once with what to install; ``baxter`` is a
function giving the robot's model, loaded only once ROS and the master answered.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import TYPE_CHECKING

from app.clock import Clock
from app.errors import InvalidInputError

if TYPE_CHECKING:
    from app.engine.ports import RobotSide
    from app.engine.screens import Screen
    from app.robot.model import BaxterModel
    from app.ros.robot_side import RosBaxter
    from app.ros.settings import RosSettings
    from app.ros.tracker import OpenNiTfSource

ROBOTS = ("sim", "ros")


@dataclass(frozen=True)
class HardwareStatus:
    """What the operator sees of the real parts, now."""

    robot: str
    """"sim" or "ros"."""
    tracker: str
    """"ros", or "" when the person source is not the ROS tracker."""
    robot_fault: str = ""
    """Why the real robot must not move now ("" when it may)."""
    users: tuple[int, ...] = ()
    """OpenNI users the ROS tracker sees, nearest first."""
    chosen: int | None = None
    """The user followed (None: none yet)."""
    pinned: bool = False
    """The operator chose that user (else: the nearest)."""


class Hardware:
    def __init__(
        self,
        robot: str = "sim",
        *,
        ros_tracker: bool = False,
        baxter: Callable[[], BaxterModel] | None = None,
        clock: Clock,
        ros_master_uri: str | None = None,
        ros_ip: str | None = None,
    ):
        if robot not in ROBOTS:
            raise InvalidInputError(f"unknown --robot {robot!r} (valid: {', '.join(ROBOTS)})")
        self.robot_kind = robot
        self.robot: RosBaxter | None = None
        self.tracker_source: OpenNiTfSource | None = None
        """The OpenNiTfSource of --tracker ros (a live source with ``poll``), else None."""
        self.ros: RosSettings | None = None
        if robot == "sim" and not ros_tracker:
            return
        from app.ros.install import require_ros

        require_ros()
        from app.ros.settings import RosSettings, init_node

        self.ros = RosSettings.from_env(ros_master_uri, ros_ip)
        init_node(self.ros)
        try:
            if ros_tracker:
                from app.ros.tracker import OpenNiTfSource

                self.tracker_source = OpenNiTfSource(clock.now)
            if robot == "ros":
                from app.ros.robot_side import RosBaxter

                assert baxter is not None, "a real robot needs its model"
                self.robot = RosBaxter(baxter(), clock, self.ros)
        except BaseException:
            self.close()
            raise

    def describe(self) -> str:
        where = f" (ROS master {self.ros.master_uri})" if self.ros is not None else ""
        tracker = "ros" if self.tracker_source is not None else "not ros"
        return f"robot: {self.robot_kind}, tracker: {tracker}{where}"

    def screens(self) -> list[Screen]:
        """Screens besides the app's own: Baxter's head display with a real robot."""
        return [] if self.robot is None else [self.robot.show_prompt]

    def robot_side(self) -> RobotSide | None:
        """The real robot for a new episode, or None (simulated)."""
        if self.robot is not None:
            self.robot.new_episode()
        return self.robot

    def status(self) -> HardwareStatus:
        fault = None if self.robot is None else self.robot.fault()
        src = self.tracker_source
        return HardwareStatus(
            self.robot_kind,
            "" if src is None else "ros",
            "" if fault is None else fault.message,
            () if src is None else tuple(u.user for u in src.users()),
            None if src is None else src.chosen,
            False if src is None else src.pinned,
        )

    def select_user(self, user: int | None) -> None:
        """Follow OpenNI user ``user`` (None or 0: the nearest)."""
        if self.tracker_source is None:
            raise InvalidInputError("only the ROS tracker has users to choose from (run with --tracker ros)")
        self.tracker_source.select_user(user or None)

    def close(self) -> None:
        if self.robot is not None:
            self.robot.close()
        if self.tracker_source is not None:
            self.tracker_source.close()
