"""Body parts B = {head, torso, left_arm, right_arm} and their poses (paper 3.1).

The vision module computes a :class:`BodyState` from each skeleton frame;
constraints read one axis of one part (``head.x``), expectations compare
whole part poses. The rule that derives each part from the joints is in
``app.vision.body_parts``.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal, get_args

import numpy as np

from app.errors import check_name
from app.geometry import Pose, yaw_of_matrix

BodyPartName = Literal["head", "torso", "left_arm", "right_arm"]
Axis = Literal["x", "y", "z", "yaw"]
BODY_PARTS: tuple[BodyPartName, ...] = get_args(BodyPartName)
AXES: tuple[Axis, ...] = get_args(Axis)
POSE_DIMENSIONS: tuple[str, ...] = ("x", "y", "z", "qx", "qy", "qz", "qw")
"""The paper's 7 dimensions of a pose, in the order of tolerance vectors."""


def check_part(name: str) -> BodyPartName:
    return check_name("body part", name, BODY_PARTS)


def check_axis(name: str) -> Axis:
    return check_name("axis", name, AXES)


@dataclass(frozen=True)
class BodyPartPose:
    """Pose of one body part in world: centre position and orientation.

    At yaw 0 a person faces the robot (looks along world -x) and every part's
    frame is aligned with world; ``yaw`` is the part frame's rotation about +z.
    """

    part: BodyPartName
    pose: Pose

    @property
    def position(self) -> np.ndarray:
        return self.pose.position

    @property
    def quat(self) -> np.ndarray:
        return self.pose.quat

    @property
    def yaw(self) -> float:
        """Heading [rad] about +z; 0 when facing the robot, + when turned left."""
        return yaw_of_matrix(self.pose.rotation)

    def value(self, axis: str) -> float:
        """The part's coordinate on a constraint axis: x, y, z [m] or yaw [rad]."""
        a = check_axis(axis)
        if a == "yaw":
            return self.yaw
        return float(self.position["xyz".index(a)])


@dataclass(frozen=True)
class BodyState:
    """All body parts at one time, plus the user's yaw (shoulder and hip lines)."""

    t: float
    """Time [s] of the skeleton frame it came from."""
    parts: dict[str, BodyPartPose]
    """part name -> pose, for every name in BODY_PARTS."""
    user_yaw: float
    """Yaw [rad] of the whole user, 0 when facing the robot."""

    def __getitem__(self, part: str) -> BodyPartPose:
        return self.parts[check_part(part)]

    def value(self, part: str, axis: str) -> float:
        return self[part].value(axis)
