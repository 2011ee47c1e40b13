"""Dressing tasks as templates of pose goals (paper section 3.2).

A template T = <P1 ... Pn> is a sequence of gripper goals, each written
relative to one tracked body part: ``T_part_gripper``. Instantiation maps
every goal into world with the part's current pose,
``T_world_gripper = T_world_part * T_part_gripper``, which is where the first
form of personalization comes from: a goal 10 cm above the head of a 1.8 m
person lands at 1.9 m.

Part frames are aligned with world while the user faces the robot (looks
along world -x): offsets are therefore written as if for a user facing the
robot (+x is behind the user, -y the user's left, +z up), and a user who turns
turns the goals with them.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal, get_args

import numpy as np

from app.arms import check_arm
from app.body.parts import BodyState, check_part
from app.body.person import ArmPose
from app.errors import InvalidInputError
from app.geometry import Pose, pose_tolerance, quat_from_yaw
from app.tasks.goals import PoseGoal

Reference = Literal["pose", "upright"]
REFERENCES: tuple[Reference, ...] = get_args(Reference)
"""How a goal follows its part: ``pose`` uses the part's full pose (a raised arm
tilts the goal with it); ``upright`` uses the part's position and yaw only, so
that tracker noise in a head's pitch or a leaning trunk does not tilt a goal
that gravity defines (a hat is lowered from straight above)."""


@dataclass(frozen=True)
class TemplateGoal:
    """One pose goal P_i of a template, relative to a body part."""

    name: str
    """Label shown to people ("above the head", "left strap at the hand")."""
    arm: str
    """"left" or "right": Baxter's gripper that must reach the goal."""
    part: str
    """Body part (head, torso, left_arm, right_arm) the goal is relative to."""
    T_part_gripper: Pose
    """Gripper pose in the part's frame: position [m] and quat (qx, qy, qz, qw)."""
    tolerance: np.ndarray
    """(7,) tolerance per dimension: x, y, z [m] and qx, qy, qz, qw."""
    reference: Reference = "pose"
    """Which of the part's pose the goal follows: see :data:`REFERENCES`."""

    def __post_init__(self) -> None:
        check_arm(self.arm)
        check_part(self.part)
        if self.reference not in REFERENCES:
            raise InvalidInputError(f"goal reference must be one of {REFERENCES}; got {self.reference!r}")
        object.__setattr__(self, "tolerance", pose_tolerance(self.tolerance, "goal tolerance"))

    def T_world_reference(self, body: BodyState) -> Pose:
        """The frame the offset is written in, from the tracked part."""
        part = body[self.part]
        if self.reference == "upright":
            return Pose(part.position, quat_from_yaw(part.yaw))
        return part.pose

    def instantiate(self, body: BodyState) -> PoseGoal:
        """This goal in world for the tracked body: T_world_part * T_part_gripper."""
        T_world_gripper = self.T_world_reference(body).compose(self.T_part_gripper)
        return PoseGoal(arm=self.arm, pose=T_world_gripper, tolerance=self.tolerance, name=self.name)


@dataclass(frozen=True)
class Template:
    """A dressing task T = <P1, ..., Pn>: goals solved in order."""

    name: str
    """Task name, the template file's stem ("hat")."""
    description: str
    """One or two sentences for the operator."""
    goals: tuple[TemplateGoal, ...]
    """The goals, in the order the robot must reach them (at least one)."""
    postures: tuple[tuple[str, str, ArmPose], ...] = ()
    """(posture "seated" | "standing", arm part, ArmPose): how the person holds that arm while the
    task is done (a seated person lifts the arm off the armrest for a sleeve); the feasible set is
    computed on it and the engine asks for it (an up/down request) before the first goal."""

    def __post_init__(self) -> None:
        if not self.goals:
            raise InvalidInputError(f"template {self.name!r} has no goals; a template needs at least one")
        object.__setattr__(self, "goals", tuple(self.goals))

    def posture(self, seated: bool) -> dict[str, ArmPose]:
        """Arm part -> the arm pose the task wants of a seated (or standing) person."""
        key = "seated" if seated else "standing"
        return {part: arm for k, part, arm in self.postures if k == key}

    @property
    def arms(self) -> tuple[str, ...]:
        """Baxter's arms the template uses, in order of first use."""
        return tuple(dict.fromkeys(g.arm for g in self.goals))

    @property
    def parts(self) -> tuple[str, ...]:
        """Body parts the goals are relative to, in order of first use."""
        return tuple(dict.fromkeys(g.part for g in self.goals))


def instantiate(template: Template, body: BodyState) -> tuple[PoseGoal, ...]:
    """Algorithm 1 line 3: every goal of ``template`` in world for the tracked ``body``."""
    return tuple(goal.instantiate(body) for goal in template.goals)
