"""The paper's own choices beside ours, as engine settings (DESIGN section 7: the paper stays available).

Where this project's engine departs from the paper on purpose, it keeps the
paper's way as a setting, so that its experiments can be run as written:

- ``failure_handling``: what a failed expectation (the user stopped short of a
  request) leads to.

  * ``"replan"`` (default): infer, then re-instantiate the goals where the
    user stopped and plan from there; a new pose is selected only if that
    plan fails. The remaining requests of the round are dropped: the user is
    never asked to go further than needed.
  * ``"reselect"`` (the paper's, end of section 3.4: "the robot infers a
    constraint, selects a new pose, and tries again"): infer, then select a
    new pose from P under the updated model and plan the interactions to it,
    without trying the arm from where the user stopped.
"""

from __future__ import annotations

from dataclasses import dataclass

from app.errors import InvalidInputError

FAILURE_HANDLINGS: tuple[str, ...] = ("replan", "reselect")


@dataclass(frozen=True)
class Variants:
    """How the engine handles a failed expectation."""

    failure_handling: str = "replan"

    def __post_init__(self) -> None:
        for name, value, valid in (("failure handling", self.failure_handling, FAILURE_HANDLINGS),):
            if value not in valid:
                raise InvalidInputError(f"unknown {name} {value!r} (valid: {', '.join(valid)})")
