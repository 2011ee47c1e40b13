"""The engine's words: phases, operator modes, outcomes and halt reasons, each defined once.

Everything else (events, the CLI's JSON, the console, storage's filters,
replay) takes its values from here: a tuple such as :data:`OUTCOMES` is read
from the ``Literal`` with ``typing.get_args``, so the type checker and the
running code see one list.
"""

from __future__ import annotations

from enum import StrEnum
from typing import Literal, get_args


class Phase(StrEnum):
    """A state of the episode engine; each runs one line of Algorithms 1 and 2 (:data:`LINES`)."""

    WAIT_STILL = "wait_still"
    INSTANTIATE = "instantiate"
    PLAN = "plan"
    EXECUTE = "execute"
    HALTED = "halted"
    SELECT = "select"
    PLAN_INTERACTIONS = "plan_interactions"
    REQUEST = "request"
    AWAIT_RESPONSE = "await_response"
    CHECK = "check"
    DONE = "done"


LINES: dict[Phase, str] = {
    Phase.WAIT_STILL: "A1.3",
    Phase.INSTANTIATE: "A1.3",
    Phase.PLAN: "A2.3",
    Phase.EXECUTE: "A2.6",
    Phase.HALTED: "A2.8",
    Phase.SELECT: "A1.6",
    Phase.PLAN_INTERACTIONS: "A1.7",
    Phase.REQUEST: "A1.8",
    Phase.AWAIT_RESPONSE: "A1.8",
    Phase.CHECK: "A1.8",
    Phase.DONE: "A1.2",
}
"""The algorithm line each phase executes (``app.engine.algorithms`` has the lines' text)."""

Mode = Literal["auto", "step", "paused", "aborted"]
"""The operator's mode: run on, one phase per step, hold, or stop (the arm halts, the episode ends)."""
MODES: tuple[Mode, ...] = get_args(Mode)

Outcome = Literal[
    "success",
    "no_placement",
    "round_limit",
    "no_response",
    "aborted",
    "not_still",
    "tracker_lost",
    "planner_error",
    "time_limit",
    "robot_fault",
]
"""How an episode ended (``EpisodeFinished.outcome``); :data:`OUTCOME_MEANINGS` says each in words."""
OUTCOMES: tuple[Outcome, ...] = get_args(Outcome)

OUTCOME_MEANINGS: dict[Outcome, str] = {
    "success": "every goal of the task reached",
    "no_placement": "no placement the robot can reach satisfies the user's limits (or none serves the task)",
    "round_limit": "the robot gave up after `max_rounds` pose selections",
    "no_response": "the person did not move at all for a request and its repeat, `unanswered_rounds` "
    "rounds in a row (nothing learned from it; the operator is told)",
    "aborted": "stopped by the operator (Stop robot)",
    "not_still": "the person did not look still for `still_timeout_s` (the operator was told why first)",
    "tracker_lost": "the tracker lost the person for `lost_timeout_s`",
    "planner_error": "the planner crashed or overran more than `planner_retries` times",
    "time_limit": "no success within `max_duration_s`",
    "robot_fault": "the robot stopped (e-stop, disabled, connection lost) or a stream stayed quiet for "
    "`robot_lost_timeout_s`",
}
"""Each outcome in words (the settings named are ``EpisodeSettings``'); the README's table is this."""

INTERRUPTED: Literal["interrupted"] = "interrupted"
"""A stored episode's end when its recording stopped first (the app was killed mid-episode): the
record's, never the engine's outcome."""
RecordOutcome = Outcome | Literal["interrupted"]
"""How a stored episode ends: the engine's outcome, or :data:`INTERRUPTED`."""

HaltReason = Literal["user_moving", "tracker_lost", "operator_pause", "operator_stop", "time_limit"]
"""Why the engine itself halted a moving arm (a robot's fault halts it too, named by the robot's
``RobotFaultReport.why``)."""
HALT_REASONS: tuple[HaltReason, ...] = get_args(HaltReason)
