"""Typed events of a dressing episode (DESIGN section 5).

Everything that happens in an episode is one of these frozen values. The
live UI, the database log and replay all consume the same stream: an event
turns into ``(kind, payload)`` with :meth:`EpisodeEvent.to_payload` and back
with :func:`event_from_payload`. Every event names the line of Algorithm 1
("A1.3") or Algorithm 2 ("A2.7") that produced it.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any, ClassVar

import numpy as np

from app.engine.vocabulary import Mode, Outcome
from app.errors import UnknownNameError
from app.frozen import freeze
from app.learning.constraints import ChangeKind
from app.planning.types import PlanStatus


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
    """Base of all events. Fields typed ``Sequence``/``Mapping`` hold tuples and read-only dicts
    (:func:`freeze` runs on every field): no consumer can change what another one sees."""

    t: float
    """Episode time [s] (simulated or wall clock, from the episode's start)."""
    line: str
    """Algorithm line executing: "A1.3" is Algorithm 1 line 3, "A2.7" Algorithm 2 line 7."""
    kind: ClassVar[str] = "event"

    def __post_init__(self) -> None:
        for f in dataclasses.fields(self):
            object.__setattr__(self, f.name, freeze(getattr(self, f.name)))

    def to_payload(self) -> dict[str, Any]:
        return {f.name: _plain(getattr(self, f.name)) for f in dataclasses.fields(self)}


@dataclass(frozen=True)
class EpisodeStarted(EpisodeEvent):
    kind: ClassVar[str] = "episode_started"
    user: str = ""
    task: str = ""
    policy: str = ""
    seed: int = 0
    constraints: Sequence[str] = ()
    """Constraints known at the start, as text ("head.x > 0.900 (conf 1.00)")."""
    known: Sequence[Mapping[str, Any]] = ()
    """The same constraints, every field (``Constraint.to_dict``), for replay."""
    clock_t0: float = 0.0
    """Clock time [s] of the episode's start (tracked frames carry clock times)."""
    q0: Mapping[str, Sequence[float]] = field(default_factory=dict)
    """arm -> (7,) joint angles [rad] at the start."""
    mode: Mode = "auto"
    """The operator's mode at the start (a console may choose step before the first tick)."""


@dataclass(frozen=True)
class GoalsInstantiated(EpisodeEvent):
    kind: ClassVar[str] = "goals_instantiated"
    goals: Sequence[Mapping[str, Any]] = ()
    """Per goal: name, arm, pose [x, y, z, qx, qy, qz, qw] in world, tolerance (7,)."""
    grid: Mapping[str, Any] | None = None
    """The occupancy grid planned around (``app.engine.payloads.grid_payload``)."""


@dataclass(frozen=True)
class PlanAttempted(EpisodeEvent):
    kind: ClassVar[str] = "plan_attempted"
    goal: str = ""
    status: PlanStatus | None = None
    """The planner's answer (``app.planning.types.PlanStatus``)."""
    reason: str = ""
    timings_ms: Mapping[str, float] = field(default_factory=dict)
    replan: bool = False


@dataclass(frozen=True)
class ArmMotionEvent(EpisodeEvent):
    """An arm sets off along a timed trajectory towards a goal (the shape of two events)."""

    goal: str = ""
    arm: str = ""
    duration_s: float = 0.0
    trajectory: Mapping[str, Any] = field(default_factory=dict)
    """The timed trajectory the arm follows from ``t`` (``app.engine.payloads``)."""


@dataclass(frozen=True)
class ExecutionStarted(ArmMotionEvent):
    kind: ClassVar[str] = "execution_started"
    waypoints: Sequence[Sequence[float]] = ()
    """(K, 7) joint waypoints [rad] of the path."""


@dataclass(frozen=True)
class ExecutionHalted(EpisodeEvent):
    kind: ClassVar[str] = "execution_halted"
    goal: str = ""
    why: str = ""
    """A ``HaltReason`` (``app.engine.vocabulary``), or the robot's fault kind (``RobotFault.why``)."""
    q: Sequence[float] = ()


@dataclass(frozen=True)
class ExecutionResumed(ArmMotionEvent):
    """After a halt, the arm follows the re-planned trajectory."""

    kind: ClassVar[str] = "execution_resumed"


@dataclass(frozen=True)
class GoalReached(EpisodeEvent):
    kind: ClassVar[str] = "goal_reached"
    goal: str = ""
    q: Sequence[float] = ()


@dataclass(frozen=True)
class GoalInfeasible(EpisodeEvent):
    kind: ClassVar[str] = "goal_infeasible"
    goal: str = ""
    reason: str = ""


@dataclass(frozen=True)
class PlacementChosen(EpisodeEvent):
    kind: ClassVar[str] = "placement_chosen"
    placement: Sequence[float] = ()
    """[x, y, yaw] of the person chosen from the feasible set."""
    policy: str = ""
    active_constraints: Sequence[str] = ()
    ignored_constraints: Sequence[str] = ()
    candidates: int = 0
    """Placements of P that satisfied the active constraints."""
    active_uids: Sequence[str] = ()
    """uids of the constraints active in this round (the others were ignored)."""
    avoided: Sequence[str] = ()
    """Moves the person did not answer in this episode, not asked for again in this choice
    (``app.engine.no_answer``; never learned): "torso.x > 1.350"."""
    feasible: Sequence[Sequence[float]] = ()
    """[[x, y, yaw], ...] every placement of the feasible set P this selection drew from (mm,
    mrad); empty when it is the set of the episode's previous selection (the consoles draw it)."""


@dataclass(frozen=True)
class NoPlacement(EpisodeEvent):
    kind: ClassVar[str] = "no_placement"
    active_constraints: Sequence[str] = ()
    advice: str = ""


@dataclass(frozen=True)
class PromptEvent(EpisodeEvent):
    """Words on Baxter's screen and the request they show, if any (the shape of two events)."""

    text: str = ""
    action: str = ""
    """The request's action ("forwards", "turn_left", ...), "" for a plain message."""
    amount: float = 0.0
    part: str = ""
    index: int = 0
    """Step i of ``of`` (1-based), 0 for a plain message."""
    of: int = 0


@dataclass(frozen=True)
class RequestShown(PromptEvent):
    """Algorithm 1 line 8 asks the person to move (a ``ScreenShown`` with the same words follows)."""

    kind: ClassVar[str] = "request_shown"


@dataclass(frozen=True)
class ScreenShown(PromptEvent):
    """What Baxter's screen shows from now on: a request, or a plain message."""

    kind: ClassVar[str] = "screen_shown"


@dataclass(frozen=True)
class PhaseChanged(EpisodeEvent):
    """The engine entered a phase (``line`` is the phase's line)."""

    kind: ClassVar[str] = "phase_changed"
    phase: str = ""
    """The phase entered: an ``app.engine.vocabulary.Phase`` value ("plan", "await_response", ...)."""


@dataclass(frozen=True)
class TrackingEvent(EpisodeEvent):
    """What the vision module says of the person from now on (the shape of four events)."""

    tracking: ClassVar[str] = ""
    """The tracking state the operator sees from now on: "stopped", "moving", "lost" or "tracked"."""


@dataclass(frozen=True)
class UserStopped(TrackingEvent):
    kind: ClassVar[str] = "user_stopped"
    tracking: ClassVar[str] = "stopped"
    parts: Mapping[str, Sequence[float]] = field(default_factory=dict)
    """part -> [x, y, z, yaw] where the user stopped."""


@dataclass(frozen=True)
class UserMoving(TrackingEvent):
    kind: ClassVar[str] = "user_moving"
    tracking: ClassVar[str] = "moving"


@dataclass(frozen=True)
class ExpectationChecked(EpisodeEvent):
    kind: ClassVar[str] = "expectation_checked"
    action: str = ""
    met: bool = False
    shortfall: Mapping[str, Mapping[str, float]] = field(default_factory=dict)
    """part -> {axis: signed shortfall [m] or [rad]} where the expectation was missed."""
    answered: bool = True
    """False: the person never began to move for the request nor its repeat, and is not where it
    asked (``app.engine.no_answer``)."""


@dataclass(frozen=True)
class ConstraintChanged(EpisodeEvent):
    kind: ClassVar[str] = "constraint_changed"
    change: ChangeKind | None = None
    """What learning did (``app.learning.constraints.ChangeKind``)."""
    constraint: str = ""
    before: Mapping[str, Any] | None = None
    after: Mapping[str, Any] | None = None
    reason: str = ""


@dataclass(frozen=True)
class TrackerLost(TrackingEvent):
    kind: ClassVar[str] = "tracker_lost"
    tracking: ClassVar[str] = "lost"


@dataclass(frozen=True)
class TrackerBack(TrackingEvent):
    kind: ClassVar[str] = "tracker_back"
    tracking: ClassVar[str] = "tracked"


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
class SpeedScaled(EpisodeEvent):
    """The safety monitor (ISO/TS 15066, ``app.engine.safety``) changed an arm's speed scale: from ``t`` on
    the arm's trajectory plays at ``scale`` (its own clock advances ``scale`` s per s; 0 holds it)."""

    kind: ClassVar[str] = "speed_scaled"
    arm: str = ""
    scale: float = 1.0
    """The new scale in [0, 1]."""
    tau: float | None = None
    """The trajectory's own clock [s] at ``t`` (None: the arm follows no trajectory)."""
    clearance_m: float | None = None
    """The arm's clearance to the person [m] that set it."""


@dataclass(frozen=True)
class ProtectiveStop(EpisodeEvent):
    """The arm came inside the protective separation: it brakes to rest on its path and holds."""

    kind: ClassVar[str] = "protective_stop"
    arm: str = ""
    clearance_m: float = 0.0
    """The arm's clearance to the person [m]."""
    stop_distance_m: float = 0.0
    """The protective separation S_p(0) [m] it fell below."""


@dataclass(frozen=True)
class ProtectiveResume(EpisodeEvent):
    """The person is clear again: the held arm speeds up along its path."""

    kind: ClassVar[str] = "protective_resume"
    arm: str = ""
    clearance_m: float = 0.0


@dataclass(frozen=True)
class ModeChanged(EpisodeEvent):
    kind: ClassVar[str] = "mode_changed"
    mode: Mode | None = None
    """The operator's new mode (``app.engine.vocabulary.Mode``)."""


@dataclass(frozen=True)
class EpisodeFinished(EpisodeEvent):
    kind: ClassVar[str] = "episode_finished"
    outcome: Outcome | None = None
    """How it ended: one of ``app.engine.vocabulary.OUTCOMES`` (``OUTCOME_MEANINGS`` in words)."""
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
        SpeedScaled,
        ProtectiveStop,
        ProtectiveResume,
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
