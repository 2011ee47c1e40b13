"""The words Baxter's screen shows for a repositioning request (DESIGN section 2).

Requests are phrased from the user's side: the user faces the robot, so
"towards me" is forwards (world -x) and "your left" is world -y. Distances are
shown in centimetres and angles in degrees, rounded to 5 (a person cannot
place themselves more finely), and never as 0: a request that is worth
making is at least 5 cm or 5 degrees.
"""

from __future__ import annotations

import math

from app.body.parts import check_part
from app.requests import check_action

STEP_CM = 5
STEP_DEG = 5
PART_WORDS = {"head": "your head", "left_arm": "your left arm", "right_arm": "your right arm"}


def round_to_step(value: float, step: int) -> int:
    """``value`` rounded to a multiple of ``step``, at least one step (half-steps round up)."""
    return max(step, step * math.floor(abs(value) / step + 0.5))


def amount_words(action: str, amount: float) -> str:
    """ "30 cm" for a translation [m], "20 degrees" for a turn [rad]."""
    if check_action(action).startswith("turn"):
        return f"{round_to_step(math.degrees(amount), STEP_DEG)} degrees"
    return f"{round_to_step(amount * 100.0, STEP_CM)} cm"


def phrase(action: str, amount: float, part: str = "torso", also_parts: tuple[str, ...] = ()) -> str:
    """The screen text for ``action(amount)`` on ``part`` (and ``also_parts``, moved alike):
    "Please move 30 cm towards me", "Please raise both arms 15 cm"."""
    check_part(part)
    for p in also_parts:
        check_part(p)
    a = amount_words(action, amount)
    if part == "torso":
        return _whole_body(action, a)
    what = PART_WORDS[part]
    if also_parts:
        both = {part, *also_parts} == {"left_arm", "right_arm"}
        what = "both arms" if both else " and ".join(PART_WORDS[p] for p in (part, *also_parts))
    if action in ("up", "down"):
        verb = "raise" if action == "up" else "lower"
        return f"Please {verb} {what} {a}"
    if action.startswith("turn"):
        side = "left" if action == "turn_left" else "right"
        return f"Please turn {what} {a} to your {side}"
    return f"Please move {what} {a} {_DIRECTION[action]}"


_DIRECTION = {
    "forwards": "towards me",
    "backwards": "back",
    "left": "to your left",
    "right": "to your right",
}


def _whole_body(action: str, a: str) -> str:
    if action in _DIRECTION:
        return f"Please move {a} {_DIRECTION[action]}"
    if action == "up":
        return f"Please raise yourself {a}"
    if action == "down":
        return f"Please lower yourself {a}"
    side = "left" if action == "turn_left" else "right"
    return f"Please turn {a} to your {side}"


_LIMIT_WORDS = {
    ("x", ">"): "cannot come closer to the robot than x = {b:.2f} m",
    ("x", "<"): "cannot move further from the robot than x = {b:.2f} m",
    ("y", ">"): "cannot move further to the user's left than y = {b:.2f} m",
    ("y", "<"): "cannot move further to the user's right than y = {b:.2f} m",
    ("z", ">"): "cannot go lower than {b:.2f} m",
    ("z", "<"): "cannot go higher than {b:.2f} m",
    ("yaw", "<"): "cannot turn further left than {d:.0f} degrees",
    ("yaw", ">"): "cannot turn further right than {d:.0f} degrees",
}


def describe_constraint(part: str, axis: str, op: str, bound: float) -> str:
    """A constraint in words for a therapist: "head cannot come closer to the robot than x = 0.90 m"."""
    words = _LIMIT_WORDS[(axis, op)].format(b=bound, d=math.degrees(bound))
    return f"{part.replace('_', ' ')} {words}"
