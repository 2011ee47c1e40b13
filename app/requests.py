"""Repositioning requests (paper section 3.4); their expectations are ``app.expectation``'s.

The eight motion actions, phrased from the user's side (DESIGN section 2):
forwards (towards the robot) is -x, backwards +x, left (the user's left) -y,
right +y, up/down +-z, turn_left +theta about +z, turn_right -theta.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal, get_args

import numpy as np

from app.body.parts import Axis, check_part
from app.errors import InvalidInputError, check_name
from app.expectation import Expectation

Action = Literal["forwards", "backwards", "left", "right", "up", "down", "turn_left", "turn_right"]
ACTIONS: tuple[Action, ...] = get_args(Action)
ACTION_AXIS: dict[str, Axis] = {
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
    return check_name("action", name, ACTIONS)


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
    also_parts: tuple[str, ...] = ()
    """Further parts the same action moves at the same time, by the same amount: up(x) on both
    arms is one request ("Please raise both arms 15 cm"), each arm with its own expectation."""

    def __post_init__(self) -> None:
        check_action(self.action)
        check_part(self.part)
        object.__setattr__(self, "also_parts", tuple(self.also_parts))
        for p in self.also_parts:
            check_part(p)
        if len(set(self.parts)) != len(self.parts) or ("torso" in self.parts and len(self.parts) > 1):
            raise InvalidInputError(
                f"a request moves distinct parts, the torso alone (it carries every part); got {self.parts}"
            )
        if not (np.isfinite(self.amount) and self.amount > 0):
            raise InvalidInputError(f"request amount must be positive; got {self.amount!r}")

    @property
    def parts(self) -> tuple[str, ...]:
        """Every part the request asks to move: ``part`` first, then ``also_parts``."""
        return (self.part, *self.also_parts)

    @property
    def axis(self) -> str:
        return ACTION_AXIS[self.action]

    @property
    def sign(self) -> float:
        """+1 when the action increases the part's coordinate on ``axis``, -1 when it decreases it."""
        return ACTION_SIGN[self.action]

    @property
    def signed_delta(self) -> float:
        """Change of the part's coordinate on ``axis`` that the request asks for."""
        return self.sign * self.amount
