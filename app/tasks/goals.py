"""Pose goals P_i = <x, y, z, qx, qy, qz, qw, TOL> (paper section 3.2).

A template holds goals relative to a body part; instantiation gives a
:class:`PoseGoal` in world, which IK and the planner take.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from app.arms import check_arm
from app.geometry import Pose, pose_tolerance, quat_align_sign


@dataclass(frozen=True)
class PoseGoal:
    """A world-frame goal for one arm's gripper, with a tolerance per dimension."""

    arm: str
    """"left" or "right": whose gripper frame (``{arm}_gripper``) must reach it."""
    pose: Pose
    """``T_world_gripper`` wanted."""
    tolerance: np.ndarray
    """(7,) |P_d - P*_d| allowed for x, y, z [m] and qx, qy, qz, qw."""
    name: str = ""
    """Label from the template ("hat", "left strap 1", ...)."""

    def __post_init__(self) -> None:
        check_arm(self.arm)
        object.__setattr__(self, "tolerance", pose_tolerance(self.tolerance, "goal tolerance"))

    @staticmethod
    def of_checked(goal: PoseGoal, pose: Pose) -> PoseGoal:
        """``goal`` moved to ``pose`` without checking again (its arm and tolerance are checked).

        For hot paths that move one goal to many places (the feasible set's placements).
        """
        moved = object.__new__(PoseGoal)
        fields = {"arm": goal.arm, "pose": pose, "tolerance": goal.tolerance, "name": goal.name}
        for name, value in fields.items():
            object.__setattr__(moved, name, value)
        return moved

    def errors(self, achieved: Pose) -> np.ndarray:
        """(7,) |P_d - P*_d| per dimension, quaternion sign chosen so q == -q."""
        q = quat_align_sign(achieved.quat, self.pose.quat)
        return np.asarray(
            np.abs(np.concatenate([self.pose.position - achieved.position, self.pose.quat - q]))
        )

    def is_satisfied_by(self, achieved: Pose) -> bool:
        """The paper's test: every dimension within its tolerance."""
        return bool(np.all(self.errors(achieved) <= self.tolerance))
