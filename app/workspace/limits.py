"""A limit in plain terms -> the paper's constraint ``b.axis op bound``, and back.

"The head cannot come closer to Baxter than 90 cm" is a limit on the head,
direction *forwards* (towards Baxter), value 90 cm: ``head.x > 0.90``. The
direction is the action the part cannot go further in (app.requests.ACTIONS),
so the axis and the inequality are exactly what the learner infers when a user
stops short of that action (``op_of_action``). Values are world coordinates:
x the distance in front of Baxter, y sideways (+ towards the person's right
when they face Baxter), z the height above the floor, in cm; yaw in degrees
(+ turned to the person's left).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

from app.body.parts import check_part
from app.errors import InvalidInputError, UnknownNameError
from app.learning.constraints import Constraint, op_of_action
from app.requests import ACTION_AXIS, ACTIONS

PHRASES: dict[str, str] = {
    "forwards": "cannot come closer to Baxter than",
    "backwards": "cannot move further from Baxter than",
    "left": "cannot move further to the person's left than",
    "right": "cannot move further to the person's right than",
    "up": "cannot rise higher than",
    "down": "cannot go lower than",
    "turn_left": "cannot turn further left than",
    "turn_right": "cannot turn further right than",
}
AXIS_WORDS: dict[str, str] = {
    "x": "x: distance in front of Baxter",
    "y": "y: sideways, + towards the person's right",
    "z": "z: height above the floor",
    "yaw": "yaw: heading, + turned left",
}
# Values a person can hold (a typo of 900 cm for 90 cm is refused): [cm] or [deg]
RANGES: dict[str, tuple[float, float]] = {
    "x": (-50, 300),
    "y": (-200, 200),
    "z": (0, 250),
    "yaw": (-180, 180),
}


def unit_of(axis: str) -> str:
    return "deg" if axis == "yaw" else "cm"


def to_display(axis: str, bound: float) -> float:
    """A bound [m] or [rad] in the UI's unit [cm] or [deg]."""
    return math.degrees(bound) if axis == "yaw" else bound * 100.0


def from_display(axis: str, value: float) -> float:
    """A value in [cm] or [deg] -> the bound [m] or [rad], range-checked."""
    lo, hi = RANGES[axis]
    if not (math.isfinite(value) and lo <= value <= hi):
        raise InvalidInputError(f"a {axis} limit must be in [{lo:g}, {hi:g}] {unit_of(axis)}; got {value!r}")
    return math.radians(value) if axis == "yaw" else value / 100.0


@dataclass(frozen=True)
class PlainLimit:
    """ "<part> cannot go further <direction> than <value>" in cm or degrees."""

    part: str
    """head, torso, left_arm, right_arm."""
    direction: str
    """The action the part cannot go further in: forwards, backwards, left, right, up, down,
    turn_left, turn_right."""
    value: float
    """Where the limit is: [cm] for x, y, z; [deg] for yaw."""

    def __post_init__(self) -> None:
        check_part(self.part)
        if self.direction not in ACTIONS:
            raise UnknownNameError("direction", self.direction, ACTIONS)

    @property
    def axis(self) -> str:
        return ACTION_AXIS[self.direction]

    def constraint(self, **fields: Any) -> Constraint:
        """The paper's constraint (``source="therapist"`` unless given)."""
        fields.setdefault("source", "therapist")
        return Constraint(
            self.part, self.axis, op_of_action(self.direction), from_display(self.axis, self.value), **fields
        )

    @property
    def text(self) -> str:
        return f"{self.part.replace('_', ' ')} {PHRASES[self.direction]} {self.value:g} {unit_of(self.axis)}"


def direction_of(c: Constraint) -> str:
    """The action whose stop infers ``c``'s axis and op."""
    return next(a for a in ACTIONS if ACTION_AXIS[a] == c.axis and op_of_action(a) == c.op)


def plain(c: Constraint) -> str:
    """``head cannot come closer to Baxter than 90 cm``."""
    return PlainLimit(c.part, direction_of(c), round(to_display(c.axis, c.bound), 1)).text
