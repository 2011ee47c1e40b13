"""What the live runner shares with the panel and the drawing: commands, the snapshot, taps.

The panel's callbacks send the commands (:class:`StartEpisode`,
:class:`SetMode`, :class:`StepOnce`, :class:`MovePerson`) to the runner.
:class:`LiveState` is a frozen snapshot the runner publishes after every
tick; the drawing thread only reads it. :class:`PlanTap` and
:class:`ScreenTap` sit between the engine and its planner and user side and
remember the last plan and the text on Baxter's screen, for drawing.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from app.planning.types import PlanRequest, PlanResult
from app.robot.model import BaxterModel

PATH_SAMPLES = 60  # gripper positions drawn along a planned trajectory


@dataclass(frozen=True)
class StartEpisode:
    """Start a new episode (the running one is aborted first)."""

    profile: str
    policy: str


@dataclass(frozen=True)
class SetMode:
    """Operator mode: "auto", "step", "paused" or "aborted" (Stop robot)."""

    mode: str


@dataclass(frozen=True)
class StepOnce:
    """Switch to step mode and run one more phase."""


@dataclass(frozen=True)
class MovePerson:
    """Move the simulated person (smoothly) to a placement."""

    x: float  # [m]
    y: float  # [m]
    yaw: float  # [rad]


@dataclass(frozen=True)
class LiveState:
    """The runner's state after a tick, for the view (never mutated)."""

    t: float = 0.0
    """Clock time [s]."""
    running: bool = False
    """An episode is under way (not done)."""
    profile: str = ""
    policy: str = ""
    task: str = ""
    phase: str = ""
    """The engine's phase ("plan", "request", ...), "" before the first episode."""
    line: str = ""
    """Algorithm line of the phase or of the last event ("A1.8")."""
    mode: str = ""
    """"auto", "step", "paused" or "aborted"."""
    q: dict = field(default_factory=dict)
    """arm -> (7,) joint angles [rad] now."""
    joints: np.ndarray | None = None
    """(15, 3) tracked skeleton in world [m], None before the first frame."""
    frame_t: float | None = None
    """Time [s] of that frame (changes when a new one arrives)."""
    grid: object = None
    """Occupancy grid of the last instantiation (what the last plan avoided)."""
    goals: tuple = ()
    """PoseGoal values of the last instantiation."""
    path: np.ndarray | None = None
    """(N, 3) gripper positions [m] along the trajectory being executed, or None."""
    constraints: tuple = ()
    """The user's Constraint values now."""
    screen: str = ""
    """Text on Baxter's screen."""
    events: tuple[str, ...] = ()
    """The last events, described, oldest first."""
    requests: int = 0
    elapsed_s: float = 0.0
    """Episode time [s] since its start."""
    outcome: str | None = None
    status: str = ""
    """What the runner is busy with (loading, building feasible sets), or ""."""
    storage_warning: str = ""
    episode_id: int | None = None
    """Database id of the episode's record, None when not recorded."""


class PlanTap:
    """A planner port that remembers its last request and result."""

    def __init__(self, inner) -> None:
        self.inner = inner
        self.last: tuple[PlanRequest, PlanResult] | None = None

    def plan(self, request: PlanRequest) -> PlanResult:
        result = self.inner.plan(request)
        self.last = (request, result)
        return result


class ScreenTap:
    """The user side, with the text last put on Baxter's screen remembered."""

    def __init__(self, user, screens=()) -> None:
        self.user = user
        self.screens = list(screens)  # more screens, e.g. Baxter's head display over ROS
        self.text = ""

    def show(self, request, text: str) -> None:
        self.text = text
        self.user.show(request, text)
        for screen in self.screens:
            screen(text)

    def frames_until(self, t: float) -> list[dict]:
        return self.user.frames_until(t)

    def robot_state(self, moving: bool, gripper_positions: np.ndarray) -> None:
        self.user.robot_state(moving, gripper_positions)

    def occupancy_grid(self, frame):
        return self.user.occupancy_grid(frame)


def gripper_path(baxter: BaxterModel, last: tuple[PlanRequest, PlanResult] | None) -> np.ndarray | None:
    """(N, 3) world gripper positions [m] along the last plan's trajectory (FK), None without one."""
    if last is None or last[1].trajectory is None:
        return None
    request, result = last
    traj = result.trajectory
    qs, _ = traj.sample_many(np.linspace(0.0, traj.duration, PATH_SAMPLES))
    arm = baxter.arm(request.arm)
    return np.array([arm.gripper_pose(q).position for q in qs])
