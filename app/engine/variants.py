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

- ``inference_rule`` (see :meth:`app.learning.constraints.ConstraintModel.infer`):
  ``"shortfall"`` (default: a constraint only for a part that fell short on
  the request's axis) or ``"every-part"`` (the paper's, section 3.5: one for
  every body part the request moves, where it stopped).

- ``no_answer`` (see :mod:`app.engine.no_answer`): what a request the person
  did not answer at all leads to (they never began to move for it nor for its
  repeat, judged against each asked part's noise floor as the stop-short rule
  is, ``app/engine/response.py``).

  * ``"ask-again"`` (default): nothing is learned; the engine selects again,
    avoiding for this episode the placements that need the unanswered move,
    and asks again when every placement needs it; after
    ``EpisodeSettings.unanswered_rounds`` such rounds in a row the episode
    ends ``no_response``, explained. No movement at all is no evidence of a
    limit where the person stands: a person who did not read the screen is
    not a person held there, and a limit learned at confidence 1 is never
    tested again (it is always active, so never asked past, so never relaxed).
  * ``"infer"`` (the paper's, section 3.5: "the vision module detects that the
    user has stopped, and is not in the expected position. Then, a constraint
    is inferred"): a stop short where the person stands, the reason saying
    that no move was seen; a ``no_placement`` that such a limit causes says so.

- ``plan_time``: the simulated time the robot waits for its plan before it
  acts on it (the arm stays still; a user who moves meanwhile makes the robot
  wait until they stop and plan again, as for any plan).

  * ``"none"`` (default): planning takes no simulated time. The live app runs
    on the wall clock, where the wait is real anyway: keep ``"none"`` there.
  * ``"measured"``: the planner's own measured time (``timings_ms["total"]``).
  * ``"modelled"``: ``modelled_plan_s`` for every plan attempt.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal, get_args

from app.errors import InvalidInputError
from app.learning.constraints import INFERENCE_RULES, InferenceRule
from app.planning.types import PlanResult

FailureHandling = Literal["replan", "reselect"]
FAILURE_HANDLINGS: tuple[FailureHandling, ...] = get_args(FailureHandling)
NoAnswer = Literal["ask-again", "infer"]
NO_ANSWERS: tuple[NoAnswer, ...] = get_args(NoAnswer)
PlanTime = Literal["none", "measured", "modelled"]
PLAN_TIMES: tuple[PlanTime, ...] = get_args(PlanTime)
MODELLED_PLAN_S = 1.0
"""[s] one plan attempt when ``plan_time = "modelled"``: the paper's case A (11.6 s: the robot
plans once and moves) minus this simulation's case A without planning time (10.5 s)."""


@dataclass(frozen=True)
class Variants:
    """How the engine handles a failed expectation and an unanswered request, learns from them, and
    counts planning time."""

    failure_handling: FailureHandling = "replan"
    inference_rule: InferenceRule = "shortfall"
    plan_time: PlanTime = "none"
    modelled_plan_s: float = MODELLED_PLAN_S
    """[s] per plan attempt, used when ``plan_time == "modelled"``."""
    no_answer: NoAnswer = "ask-again"
    """What a request the person did not answer at all leads to (app/engine/no_answer.py)."""

    def __post_init__(self) -> None:
        for name, value, valid in (
            ("failure handling", self.failure_handling, FAILURE_HANDLINGS),
            ("inference rule", self.inference_rule, INFERENCE_RULES),
            ("no-answer handling", self.no_answer, NO_ANSWERS),
            ("plan time", self.plan_time, PLAN_TIMES),
        ):
            if value not in valid:
                raise InvalidInputError(f"unknown {name} {value!r} (valid: {', '.join(valid)})")
        s = self.modelled_plan_s
        if not (isinstance(s, int | float) and 0.0 <= s < 600.0):
            raise InvalidInputError(f"modelled plan time must be a number in [0, 600) s; got {s!r}")

    def plan_wait_s(self, result: PlanResult) -> float:
        """[s] how long the robot waits for ``result`` in simulated time."""
        if self.plan_time == "measured":
            return float(result.timings_ms.get("total", 0.0)) / 1e3
        if self.plan_time == "modelled":
            return float(self.modelled_plan_s)
        return 0.0


@dataclass(frozen=True)
class PlanWait:
    """A plan the robot has but acts on only from ``ready_at`` [s], when its planning time is over."""

    result: PlanResult
    ready_at: float

    @staticmethod
    def start(result: PlanResult, t: float, variants: Variants) -> PlanWait:
        return PlanWait(result, t + variants.plan_wait_s(result))

    def ready(self, t: float) -> bool:
        return t >= self.ready_at - 1e-9
