"""Body-part values of a noise-free skeleton, exactly as the vision module computes them.

The simulated user's hidden limits are checked on these values ("head.x"
etc.), so that a limit of 0.9 m on the head is where vision sees the head
stop, not some other point of the body model. Positions are computed here
for many skeletons at once with vision's own rule and constants (head and
torso joints, the arm's centre of mass from Winter's segment masses); yaw
goes through ``app.vision.body_parts.body_state`` itself, one skeleton at a
time. ``tests/simuser/test_reach.py`` checks the two agree.
"""

from __future__ import annotations

import numpy as np

from app.body.parts import BodyState
from app.skeleton import JOINT_INDEX, SkeletonFrame
from app.vision.body_parts import FOREARM_HAND_MASS, UPPER_ARM_COM, UPPER_ARM_MASS, body_state

_W_UPPER = UPPER_ARM_MASS / (UPPER_ARM_MASS + FOREARM_HAND_MASS)
_AXIS = {"x": 0, "y": 1, "z": 2}


def body_state_of(joints_world: np.ndarray, t: float = 0.0) -> BodyState:
    """Vision's BodyState of one (15, 3) world skeleton."""
    return body_state(SkeletonFrame(t, joints_world, "world"))


def part_positions(joints: np.ndarray, part: str) -> np.ndarray:
    """(M, 3) position of ``part`` for (M, 15, 3) world skeletons, by vision's rule."""
    if part in ("head", "torso"):
        return joints[:, JOINT_INDEX[part]]
    side = part.removesuffix("_arm")
    s, e, h = (joints[:, JOINT_INDEX[f"{side}_{j}"]] for j in ("shoulder", "elbow", "hand"))
    upper = s + (e - s) * UPPER_ARM_COM
    value: np.ndarray = upper * _W_UPPER + 0.5 * (e + h) * (1.0 - _W_UPPER)
    return value


def part_values(joints_world: np.ndarray, keys: tuple[tuple[str, str], ...]) -> np.ndarray:
    """(M, K) values of (part, axis) ``keys`` for M world skeletons (M, 15, 3)."""
    j = np.asarray(joints_world, dtype=float).reshape(-1, 15, 3)
    out = np.empty((j.shape[0], len(keys)))
    states: list[BodyState] | None = None
    for c, (part, axis) in enumerate(keys):
        if axis in _AXIS:
            out[:, c] = part_positions(j, part)[:, _AXIS[axis]]
        else:
            states = states or [body_state_of(row) for row in j]
            out[:, c] = [s.value(part, axis) for s in states]
    return out
