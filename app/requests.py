"""Repositioning requests and their expectations (paper section 3.4).

The eight motion actions, phrased from the user's side (DESIGN section 2):
forwards (towards the robot) is -x, backwards +x, left (the user's left) -y,
right +y, up/down +-z, turn_left +theta about +z, turn_right -theta.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

import numpy as np

from app.body.parts import BodyPartPose, check_part
from app.errors import InvalidInputError, UnknownNameError

Action = Literal["forwards", "backwards", "left", "right", "up", "down", "turn_left", "turn_right"]
ACTIONS: tuple[str, ...] = (
    "forwards",
    "backwards",
    "left",
    "right",
    "up",
    "down",
    "turn_left",
    "turn_right",
)
ACTION_AXIS: dict[str, str] = {
    "forwards": "x",
    "backwards": "x",
    "left": "y",
    "right": "y",
    "up": "z",
    "down": "z",
    "turn_left": "yaw",
    "turn_right": "yaw",
}
ACTION_SIGN: dict[str, float] = {
    "forwards": -1.0,
    "backwards": 1.0,
    "left": -1.0,
    "right": 1.0,
    "up": 1.0,
    "down": -1.0,
    "turn_left": 1.0,
    "turn_right": -1.0,
}


def check_action(name: str) -> Action:
    if name not in ACTIONS:
        raise UnknownNameError("action", name, ACTIONS)
    return name  # type: ignore[return-value]


@dataclass(frozen=True)
class Expectation:
    """e = <b, L, TOL>: where body part b should be once the user stops."""

    expected: BodyPartPose
    """L: the expected pose of the part, in world."""
    tolerance: np.ndarray
    """(7,) TOL for x, y, z [m] and qx, qy, qz, qw."""

    @property
    def part(self) -> str:
        return self.expected.part

    def __post_init__(self) -> None:
        tol = np.array(self.tolerance, dtype=float)
        if tol.shape != (7,) or np.any(~np.isfinite(tol)) or np.any(tol <= 0):
            raise InvalidInputError(f"expectation tolerance must be 7 positive numbers; got {tol!r}")
        tol.setflags(write=False)
        object.__setattr__(self, "tolerance", tol)


@dataclass(frozen=True)
class RepositioningRequest:
    """One motion action asked of the user, e.g. forwards(0.3) on the torso."""

    action: Action
    amount: float
    """Distance [m] for translations, angle [rad] for turns; always > 0."""
    part: str
    """Body part the request moves: "torso" moves the whole user."""
    expectations: tuple[Expectation, ...]
    """What vision should see once the user stops."""
    text: str
    """The words on Baxter's screen, from the user's side."""

    def __post_init__(self) -> None:
        check_action(self.action)
        check_part(self.part)
        if not (np.isfinite(self.amount) and self.amount > 0):
            raise InvalidInputError(f"request amount must be positive; got {self.amount!r}")

    @property
    def axis(self) -> str:
        return ACTION_AXIS[self.action]

    @property
    def signed_delta(self) -> float:
        """Change of the part's coordinate on ``axis`` that the request asks for."""
        return ACTION_SIGN[self.action] * self.amount
