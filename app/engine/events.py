"""Typed events of a dressing episode (DESIGN section 5).

Everything that happens in an episode is one of these frozen values. The
live UI, the database log and replay all consume the same stream: an event
turns into ``(kind, payload)`` with :meth:`EpisodeEvent.to_payload` and back
with :func:`event_from_payload`. Every event names the line of Algorithm 1
("A1.3") or Algorithm 2 ("A2.7") that produced it.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from typing import Any, ClassVar

import numpy as np

from app.errors import UnknownNameError


def _plain(v: Any) -> Any:
    """JSON-friendly copy of a value (numpy arrays and scalars become lists and floats)."""
    if isinstance(v, np.ndarray):
        return v.tolist()
    if isinstance(v, np.generic):
        return v.item()
    if isinstance(v, dict):
        return {str(k): _plain(x) for k, x in v.items()}
    if isinstance(v, list | tuple):
        return [_plain(x) for x in v]
    return v


@dataclass(frozen=True)
class EpisodeEvent:
    """Base of all events."""

    t: float
    """Episode time [s] (simulated or wall clock, from the episode's start)."""
    line: str
    """Algorithm line executing: "A1.3" is Algorithm 1 line 3, "A2.7" Algorithm 2 line 7."""
    kind: ClassVar[str] = "event"

    def to_payload(self) -> dict[str, Any]:
        return {f.name: _plain(getattr(self, f.name)) for f in dataclasses.fields(self)}


@dataclass(frozen=True)
class EpisodeStarted(EpisodeEvent):
    kind: ClassVar[str] = "episode_started"
    user: str = ""
    task: str = ""
    policy: str = ""
    seed: int = 0
    constraints: list[str] = field(default_factory=list)
    """Constraints known at the start, as text ("head.x > 0.900 (conf 1.00)")."""
    known: list[dict] = field(default_factory=list)
    """The same constraints, every field (``Constraint.to_dict``), for replay."""
    clock_t0: float = 0.0
    """Clock time [s] of the episode's start (tracked frames carry clock times)."""
    q0: dict = field(default_factory=dict)
    """arm -> (7,) joint angles [rad] at the start."""
    mode: str = "auto"
    """The operator's mode at the start (a console may choose step before the first tick)."""


@dataclass(frozen=True)
class GoalsInstantiated(EpisodeEvent):
    kind: ClassVar[str] = "goals_instantiated"
    goals: list[dict] = field(default_factory=list)
    """Per goal: name, arm, pose [x, y, z, qx, qy, qz, qw] in world, tolerance (7,)."""
    grid: dict | None = None
    """The occupancy grid planned around (``app.engine.payloads.grid_payload``)."""


@dataclass(frozen=True)
class PlanAttempted(EpisodeEvent):
    kind: ClassVar[str] = "plan_attempted"
    goal: str = ""
    status: str = ""
    """"ok", "unreachable", "no_path", "error" or "timeout"."""
    reason: str = ""
    timings_ms: dict = field(default_factory=dict)
    replan: bool = False


@dataclass(frozen=True)
class ExecutionStarted(EpisodeEvent):
    kind: ClassVar[str] = "execution_started"
    goal: str = ""
    arm: str = ""
    duration_s: float = 0.0
    waypoints: list = field(default_factory=list)
    """(K, 7) joint waypoints [rad] of the path."""
    trajectory: dict = field(default_factory=dict)
    """The timed trajectory the arm follows from ``t`` (``app.engine.payloads``)."""


@dataclass(frozen=True)
class ExecutionHalted(EpisodeEvent):
    kind: ClassVar[str] = "execution_halted"
    goal: str = ""
    why: str = ""
    """"user_moving", "tracker_lost", "operator_pause" or "operator_stop"."""
    q: list = field(default_factory=list)


@dataclass(frozen=True)
class ExecutionResumed(EpisodeEvent):
    kind: ClassVar[str] = "execution_resumed"
    goal: str = ""
    arm: str = ""
    duration_s: float = 0.0
    trajectory: dict = field(default_factory=dict)
    """The re-planned timed trajectory the arm follows from ``t``."""


@dataclass(frozen=True)
class GoalReached(EpisodeEvent):
    kind: ClassVar[str] = "goal_reached"
    goal: str = ""
    q: list = field(default_factory=list)


@dataclass(frozen=True)
class GoalInfeasible(EpisodeEvent):
    kind: ClassVar[str] = "goal_infeasible"
    goal: str = ""
    reason: str = ""


@dataclass(frozen=True)
class PlacementChosen(EpisodeEvent):
    kind: ClassVar[str] = "placement_chosen"
    placement: list = field(default_factory=list)
    """[x, y, yaw] of the person chosen from the feasible set."""
    policy: str = ""
    active_constraints: list[str] = field(default_factory=list)
    ignored_constraints: list[str] = field(default_factory=list)
    candidates: int = 0
    """Placements of P that satisfied the active constraints."""
    active_uids: list[str] = field(default_factory=list)
    """uids of the constraints active in this round (the others were ignored)."""
    feasible: list = field(default_factory=list)
    """[[x, y, yaw], ...] every placement of the feasible set P this selection drew from (mm,
    mrad); empty when it is the set of the episode's previous selection (the consoles draw it)."""


@dataclass(frozen=True)
class NoPlacement(EpisodeEvent):
    kind: ClassVar[str] = "no_placement"
    active_constraints: list[str] = field(default_factory=list)
    advice: str = ""


@dataclass(frozen=True)
class RequestShown(EpisodeEvent):
    kind: ClassVar[str] = "request_shown"
    action: str = ""
    amount: float = 0.0
    part: str = ""
    text: str = ""
    index: int = 0
    of: int = 0


@dataclass(frozen=True)
class ScreenShown(EpisodeEvent):
    """What Baxter's screen shows from now on: a request, or a plain message."""

    kind: ClassVar[str] = "screen_shown"
    text: str = ""
    action: str = ""
    """The request's action ("forwards", "turn_left", ...), "" for a plain message."""
    amount: float = 0.0
    part: str = ""
    index: int = 0
    """Step i of ``of`` (1-based), 0 for a plain message."""
    of: int = 0


@dataclass(frozen=True)
class PhaseChanged(EpisodeEvent):
    """The engine entered a phase (``line`` is the phase's line)."""

    kind: ClassVar[str] = "phase_changed"
    phase: str = ""


@dataclass(frozen=True)
class UserStopped(EpisodeEvent):
    kind: ClassVar[str] = "user_stopped"
    parts: dict = field(default_factory=dict)
    """part -> [x, y, z, yaw] where the user stopped."""


@dataclass(frozen=True)
class UserMoving(EpisodeEvent):
    kind: ClassVar[str] = "user_moving"


@dataclass(frozen=True)
class ExpectationChecked(EpisodeEvent):
    kind: ClassVar[str] = "expectation_checked"
    action: str = ""
    met: bool = False
    shortfall: dict = field(default_factory=dict)
    """part -> {axis: signed shortfall [m] or [rad]} where the expectation was missed."""


@dataclass(frozen=True)
class ConstraintChanged(EpisodeEvent):
    kind: ClassVar[str] = "constraint_changed"
    change: str = ""
    """"inferred", "updated", "relaxed" or "confidence_changed"."""
    constraint: str = ""
    before: dict | None = None
    after: dict | None = None
    reason: str = ""


@dataclass(frozen=True)
class TrackerLost(EpisodeEvent):
    kind: ClassVar[str] = "tracker_lost"


@dataclass(frozen=True)
class TrackerBack(EpisodeEvent):
    kind: ClassVar[str] = "tracker_back"


@dataclass(frozen=True)
class RobotFault(EpisodeEvent):
    """The robot must not move (e-stop, disabled, connection lost): the arm holds; the episode ends
    (or, while a transient fault lasts, holds)."""

    kind: ClassVar[str] = "robot_fault"
    why: str = ""
    """"estop", "disabled", "robot_error", "master_lost", "joint_states_quiet", "state_quiet", ..."""
    message: str = ""
    """What the robot side reported, in words for the operator."""
    transient: bool = False
    """The episode holds until the robot is back (``RobotBack``) instead of ending."""


@dataclass(frozen=True)
class RobotBack(EpisodeEvent):
    """A transient robot fault cleared: the episode goes on (a halted motion is re-planned)."""

    kind: ClassVar[str] = "robot_back"


@dataclass(frozen=True)
class StillnessWait(EpisodeEvent):
    """The engine has waited ``waited_s`` for the person to look still: the operator's word on why."""

    kind: ClassVar[str] = "stillness_wait"
    waited_s: float = 0.0
    """How long the engine has waited [s]."""
    noise_mm: float | None = None
    """The tracker's noise the vision measured [mm] (head and torso), None if not measured."""
    tolerance_mm: float = 0.0
    """The user's stillness tolerance in use [mm]."""
    too_noisy: bool = False
    """The noise alone spreads the person wider than the tolerance: the tracker cannot show them still."""
    text: str = ""
    """The message for the operator's console, in full."""


@dataclass(frozen=True)
class ModeChanged(EpisodeEvent):
    kind: ClassVar[str] = "mode_changed"
    mode: str = ""
    """"auto", "step", "paused" or "aborted"."""


@dataclass(frozen=True)
class EpisodeFinished(EpisodeEvent):
    kind: ClassVar[str] = "episode_finished"
    outcome: str = ""
    """"success", "no_placement", "round_limit", "aborted", "not_still", "tracker_lost",
    "planner_error", "time_limit" or "robot_fault"."""
    message: str = ""
    requests: int = 0
    duration_s: float = 0.0


EVENT_TYPES: dict[str, type[EpisodeEvent]] = {
    cls.kind: cls
    for cls in (
        EpisodeStarted,
        GoalsInstantiated,
        PlanAttempted,
        ExecutionStarted,
        ExecutionHalted,
        ExecutionResumed,
        GoalReached,
        GoalInfeasible,
        PlacementChosen,
        NoPlacement,
        RequestShown,
        ScreenShown,
        PhaseChanged,
        UserStopped,
        UserMoving,
        ExpectationChecked,
        ConstraintChanged,
        TrackerLost,
        TrackerBack,
        RobotFault,
        RobotBack,
        StillnessWait,
        ModeChanged,
        EpisodeFinished,
    )
}


def event_from_payload(kind: str, payload: dict[str, Any]) -> EpisodeEvent:
    """Rebuild a stored event (for replay); unknown kinds raise UnknownNameError (a KeyError)."""
    try:
        cls = EVENT_TYPES[kind]
    except KeyError:
        raise UnknownNameError("event kind", kind, tuple(EVENT_TYPES)) from None
    names = {f.name for f in dataclasses.fields(cls)}
    return cls(**{k: v for k, v in payload.items() if k in names})
