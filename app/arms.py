"""Baxter's two arms by name (no pinocchio: light enough for replay and the goals)."""

from __future__ import annotations

from typing import Literal

from app.errors import UnknownNameError

ArmName = Literal["left", "right"]
ARMS: tuple[str, ...] = ("left", "right")
ARM_JOINT_SUFFIXES = ("s0", "s1", "e0", "e1", "w0", "w1", "w2")


def check_arm(arm: str) -> ArmName:
    if arm not in ARMS:
        raise UnknownNameError("arm", arm, ARMS)
    return arm  # type: ignore[return-value]


def gripper_frame(arm: str) -> str:
    return f"{check_arm(arm)}_gripper"
