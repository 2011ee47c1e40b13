"""The frozen snapshot of everything a console screen shows of one episode.

Built only by :func:`app.snapshot.reducer.reduce` from the engine's events
and the tracked frames, live or stored; drawn by the operator's console,
replay and the therapist's view. No viser here, and no engine internals:
what is not in an event or a frame is not in a snapshot.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field

import numpy as np

from app.body.occupancy import OccupancyGrid
from app.engine.events import EpisodeEvent
from app.engine.vocabulary import Mode, RecordOutcome
from app.frozen import ReadOnlyDict
from app.learning.constraints import Constraint
from app.planning.trajectory import JointTrajectory
from app.screen.state import ScreenState
from app.tasks.goals import PoseGoal

ARMS = ("left", "right")
TRACKING_STATES = ("none", "tracked", "moving", "stopped", "lost")
N_RECENT = 8  # events kept for the panel's list


@dataclass(frozen=True)
class Tick:
    """A reducer item: time goes on to ``t`` [s] of episode time (the robot's joints follow)."""

    t: float


@dataclass(frozen=True)
class ArmMotion:
    """One arm: at rest at ``q_rest``, or following ``trajectory``, whose own clock read ``tau0`` [s] at
    episode time ``t0`` [s] and advances ``scale`` s per s since (the safety monitor's speed scale,
    as the robot plays it: 0 holds the arm on its path)."""

    q_rest: np.ndarray
    trajectory: JointTrajectory | None = None
    t0: float = 0.0
    tau0: float = 0.0
    scale: float = 1.0

    def tau(self, t: float) -> float:
        """The trajectory's own clock [s] at episode time t."""
        return self.tau0 + self.scale * (t - self.t0)

    def q(self, t: float) -> np.ndarray:
        """(7,) joint angles [rad] at episode time t."""
        if self.trajectory is None:
            return self.q_rest
        return self.trajectory.sample(self.tau(t))[0]

    def moving(self, t: float) -> bool:
        return self.trajectory is not None and self.tau(t) < self.trajectory.duration


@dataclass(frozen=True)
class PlannedPath:
    """The trajectory being executed (drawn as the gripper's path)."""

    arm: str
    trajectory: JointTrajectory
    goal: str = ""


@dataclass(frozen=True)
class Snapshot:
    """One episode as a screen shows it at time ``t``."""

    t: float = 0.0
    """Episode time [s] of the last Tick."""
    started: bool = False
    user: str = ""
    task: str = ""
    policy: str = ""
    seed: int = 0
    clock_t0: float = 0.0
    """Clock time [s] of the episode's start (frames carry clock times)."""
    phase: str = ""
    """The engine's phase (an ``app.engine.vocabulary.Phase`` value), "" before the start."""
    line: str = ""
    """Algorithm line executing ("A1.8"): the last event's or the phase's."""
    mode: Mode = "auto"
    outcome: RecordOutcome | None = None
    """The engine's outcome; a replay of an interrupted record ends in ``INTERRUPTED``."""
    message: str = ""
    requests: int = 0
    """Requests shown so far."""
    motions: tuple[ArmMotion, ...] = ()
    """Per arm in ``ARMS`` order: what it does (for :attr:`q` at later times)."""
    q: Mapping[str, np.ndarray] = field(default_factory=ReadOnlyDict)
    """arm -> (7,) joint angles [rad] at ``t``."""
    robot_moving: bool = False
    skeleton: np.ndarray | None = None
    """(15, 3) tracked joints in world [m], None before the first frame."""
    skeleton_t: float | None = None
    """Episode time [s] of that frame."""
    confidence: np.ndarray | None = None
    tracking: str = "none"
    """"none" (no frame yet), "tracked", "moving", "stopped" or "lost"."""
    grid: OccupancyGrid | None = None
    """The grid of the last instantiation (one object until the next: not copied per tick)."""
    goals: tuple[PoseGoal, ...] = ()
    goal_index: int = 0
    """Goals reached so far."""
    path: PlannedPath | None = None
    placement: tuple[float, float, float] | None = None
    """Requested placement (x, y, yaw) of the person, from the last selection."""
    feasible: np.ndarray | None = None
    """(N, 3) the feasible placements P (x, y, yaw) the last selection drew from; None before."""
    screen: ScreenState = field(default_factory=ScreenState)
    """Baxter's screen: text, the request's action, part and amount, step i of n."""
    constraints: tuple[Constraint, ...] = ()
    active: frozenset[str] | None = None
    """uids of the constraints active this round; None before the first selection."""
    last_event: EpisodeEvent | None = None
    recent: tuple[EpisodeEvent, ...] = ()
    """The last ``N_RECENT`` events, oldest first."""

    @property
    def done(self) -> bool:
        return self.outcome is not None

    def is_active(self, c: Constraint) -> bool | None:
        """Active in this round (True/False), or None before any selection."""
        return None if self.active is None else c.uid in self.active
