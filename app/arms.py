"""Baxter's two arms by name (no pinocchio: light enough for replay and the goals)."""

from __future__ import annotations

from typing import Literal, get_args

from app.errors import check_name

ArmName = Literal["left", "right"]
ARMS: tuple[ArmName, ...] = get_args(ArmName)
ARM_JOINT_SUFFIXES = ("s0", "s1", "e0", "e1", "w0", "w1", "w2")


def check_arm(arm: str) -> ArmName:
    return check_name("arm", arm, ARMS)


def gripper_frame(arm: str) -> str:
    return f"{check_arm(arm)}_gripper"


def other_arm(arm: str) -> ArmName:
    """The arm that is not ``arm``: the one a plan for ``arm`` must keep clear of."""
    return "left" if check_arm(arm) == "right" else "right"
