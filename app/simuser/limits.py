"""A simulated user's hidden limits, written as the paper writes constraints.

``"head.x > 0.9"`` means the head cannot come closer than 0.9 m to the robot
(paper section 4.1); ``"head.y > -0.2"`` that it cannot move more than 0.2 m
to the user's left. Axes x, y, z are world metres, yaw is radians (0 facing
the robot, + turned to the user's left). The value a limit reads is the body
part's value as the vision module computes it from the joints.

These are the truth the robot must learn, not the robot's learned
constraints (those live in ``app.learning.constraints``).
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass
from typing import Literal

from app.body.parts import AXES, BODY_PARTS
from app.errors import InvalidInputError

_LIMIT_RE = re.compile(
    r"^\s*(?P<part>[A-Za-z_]+)\s*\.\s*(?P<axis>[A-Za-z_]+)\s*(?P<op>[<>])\s*"
    r"(?P<bound>[-+]?(\d+(\.\d*)?|\.\d+)([eE][-+]?\d+)?)\s*$"
)
LIMIT_SYNTAX = "'<part>.<axis> > <number>' or '<part>.<axis> < <number>', e.g. 'head.x > 0.9'"
MAX_POSITION_BOUND = 5.0  # [m] any |x|, |y|, |z| bound beyond this is a typo


@dataclass(frozen=True)
class Limit:
    """One hidden limit ``part.axis op bound``: the part cannot pass ``bound``."""

    part: str
    """Body part: head, torso, left_arm or right_arm."""
    axis: str
    """x, y, z [m] or yaw [rad]."""
    op: Literal[">", "<"]
    """``>``: the value stays above ``bound``; ``<``: it stays below."""
    bound: float
    """The value that cannot be passed [m or rad]."""

    def __post_init__(self) -> None:
        if self.part not in BODY_PARTS:
            raise InvalidInputError(f"unknown body part {self.part!r} (valid: {', '.join(BODY_PARTS)})")
        if self.axis not in AXES:
            raise InvalidInputError(f"unknown axis {self.axis!r} (valid: {', '.join(AXES)})")
        if self.op not in (">", "<"):
            raise InvalidInputError(f"limit operator must be '>' or '<'; got {self.op!r}")
        b = float(self.bound)
        top = math.pi if self.axis == "yaw" else MAX_POSITION_BOUND
        if not (math.isfinite(b) and -top <= b <= top):
            unit = "rad" if self.axis == "yaw" else "m"
            raise InvalidInputError(
                f"limit bound on {self.axis} must be in [{-top:g}, {top:g}] {unit}; got {b}"
            )
        object.__setattr__(self, "bound", b)

    def allows(self, value: float) -> bool:
        """True when ``value`` lies on the permitted side (the bound itself is reachable)."""
        return value >= self.bound if self.op == ">" else value <= self.bound

    def excess(self, value: float) -> float:
        """How far [m or rad] ``value`` lies past the bound; 0 when allowed."""
        return max(0.0, self.bound - value) if self.op == ">" else max(0.0, value - self.bound)

    def __str__(self) -> str:
        return f"{self.part}.{self.axis} {self.op} {self.bound:g}"


def parse_limit(text: str) -> Limit:
    """``"head.x > 0.9"`` -> Limit; raises InvalidInputError saying what is valid."""
    if not isinstance(text, str):
        raise InvalidInputError(f"a limit must be a string like {LIMIT_SYNTAX}; got {text!r}")
    m = _LIMIT_RE.match(text)
    if not m:
        raise InvalidInputError(f"malformed limit {text!r}: write {LIMIT_SYNTAX}")
    return Limit(m["part"], m["axis"], ">" if m["op"] == ">" else "<", float(m["bound"]))  # [<>] matched
