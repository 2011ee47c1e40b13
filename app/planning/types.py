"""The planner's typed request and response (they cross the worker's process boundary).

A :class:`PlanRequest` is validated when it is made, so that bad input fails
in the caller with a message naming the field, not somewhere inside the
worker. Joint limits need the robot model, so "q_start within the arm's
limits" is checked by the planner itself (it raises the same error type).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Literal, SupportsFloat, get_args

import numpy as np

from app.arms import check_arm
from app.body.occupancy import OccupancyGrid
from app.budget import WALL_FACTOR
from app.errors import InvalidInputError
from app.geometry import Pose
from app.tasks.goals import PoseGoal

if TYPE_CHECKING:
    from app.planning.trajectory import JointTrajectory

PlanStatus = Literal["ok", "unreachable", "no_path", "error", "timeout"]
PLAN_STATUSES: tuple[PlanStatus, ...] = get_args(PlanStatus)
PlanMethod = Literal["none", "direct", "rrt_connect"]
TIMING_KEYS: tuple[str, ...] = ("environment", "ik", "plan", "simplify", "recheck", "timing", "total")


def joint_vector(name: str, q: object) -> np.ndarray:
    """(7,) read-only float array, or :class:`InvalidInputError` naming ``name``."""
    try:
        a = np.array(q, dtype=float)
    except (TypeError, ValueError):
        raise InvalidInputError(f"{name} must be 7 joint angles [rad]; got {q!r}") from None
    if a.shape != (7,):
        raise InvalidInputError(f"{name} must be 7 joint angles [rad] (s0 s1 e0 e1 w0 w1 w2); got {a.shape}")
    if not np.all(np.isfinite(a)):
        raise InvalidInputError(f"{name} must be finite; got {a.tolist()} (NaN or inf)")
    a.setflags(write=False)
    return a


def _positive(name: str, v: object, allow_zero: bool = False) -> float:
    try:
        if not isinstance(v, SupportsFloat | str):
            raise TypeError(v)
        f = float(v)
    except (TypeError, ValueError):
        raise InvalidInputError(f"{name} must be a number [s]; got {v!r}") from None
    if not np.isfinite(f) or f < 0 or (f == 0 and not allow_zero):
        bound = ">= 0" if allow_zero else "> 0"
        raise InvalidInputError(f"{name} must be finite and {bound}; got {v!r}")
    return f


@dataclass(frozen=True)
class PlanRequest:
    """Plan one arm from ``q_start`` to a joint configuration reaching ``goal``."""

    arm: str
    """"left" or "right"."""
    q_start: np.ndarray
    """(7,) start joint configuration [rad], within the arm's limits and collision-free."""
    goal: PoseGoal
    """World-frame gripper goal with tolerances; ``goal.arm`` must equal ``arm``."""
    grid: OccupancyGrid | None = None
    """The person (and wheelchair) as voxels; None plans against the robot alone."""
    T_world_grid: Pose | None = None
    """Pose of the grid's frame in world; required when ``grid.frame`` is not "world"."""
    seed: int = 0
    """Seed of IK restarts and of RRT-Connect's sampler: same request, same answer."""
    time_budget_s: float = 0.5
    """Budget of RRT-Connect [s]: the planning thread's CPU time, capped at 4x in wall-clock time."""
    simplify_budget_s: float = 0.05
    """Budget of path simplification [s], counted the same way."""
    speed_ratio: float | None = None
    """Fraction of the velocity and acceleration limits; None: the robot config's (0.3)."""
    other_arm_q: np.ndarray | None = None
    """(7,) where the other arm stands still [rad]; None: where it was last, at first its home."""
    body_grid: OccupancyGrid | None = None
    """The person's true body (no safety margin, no wheelchair) in ``grid``'s frame. Given, a start
    whose gripper alone is inside the person's margin (they came closer to a gripper holding at
    them) is first backed out (``app.planning.retreat``); None: such a start is refused."""

    def __post_init__(self) -> None:
        check_arm(self.arm)
        object.__setattr__(self, "q_start", joint_vector("q_start", self.q_start))
        if self.other_arm_q is not None:
            object.__setattr__(self, "other_arm_q", joint_vector("other_arm_q", self.other_arm_q))
        if not isinstance(self.goal, PoseGoal):
            raise InvalidInputError(f"goal must be a PoseGoal; got {type(self.goal).__name__}")
        if self.goal.arm != self.arm:
            raise InvalidInputError(
                f"goal is for the {self.goal.arm} arm but the request plans the {self.arm} arm"
            )
        self._check_grid()
        if isinstance(self.seed, bool) or not isinstance(self.seed, int | np.integer):
            raise InvalidInputError(f"seed must be an integer; got {self.seed!r}")
        object.__setattr__(self, "seed", int(self.seed))
        object.__setattr__(self, "time_budget_s", _positive("time_budget_s", self.time_budget_s))
        object.__setattr__(
            self, "simplify_budget_s", _positive("simplify_budget_s", self.simplify_budget_s, allow_zero=True)
        )
        if self.speed_ratio is not None:
            r = _positive("speed_ratio", self.speed_ratio)
            if r > 1.0:
                raise InvalidInputError(f"speed_ratio must be in (0, 1]; got {self.speed_ratio!r}")
            object.__setattr__(self, "speed_ratio", r)

    def _check_grid(self) -> None:
        b = self.body_grid  # beside grid=None too: the worker sends the grid apart (by its token)
        if b is not None and (not isinstance(b, OccupancyGrid) or b.is_empty):
            raise InvalidInputError(f"body_grid must be a non-empty OccupancyGrid or None; got {b!r:.60}")
        g = self.grid
        if g is not None:
            if not isinstance(g, OccupancyGrid):
                raise InvalidInputError(f"grid must be an OccupancyGrid or None; got {type(g).__name__}")
            if g.is_empty:
                raise InvalidInputError(
                    "grid has no occupied voxels (an empty grid would hide the person); "
                    "pass grid=None to plan against the robot alone"
                )
            if g.frame != "world" and self.T_world_grid is None:
                raise InvalidInputError(f"grid is in frame {g.frame!r}: T_world_grid is required")
        given: object = self.T_world_grid  # from untyped callers: checked, not trusted
        if given is not None and not isinstance(given, Pose):
            raise InvalidInputError(f"T_world_grid must be a Pose or None; got {type(given).__name__}")

    @property
    def effective_budget_s(self) -> float:
        """Planning plus simplification budget [s] (CPU time)."""
        return self.time_budget_s + self.simplify_budget_s

    @property
    def wall_cap_s(self) -> float:
        """The most wall-clock time those budgets may take [s] (``app.budget.WALL_FACTOR`` x):
        what the worker's overrun guard adds its margin to."""
        return self.effective_budget_s * WALL_FACTOR


def _empty_path() -> np.ndarray:
    return np.zeros((0, 7))


@dataclass(frozen=True)
class PlanResult:
    """The planner's answer. Only ``status == "ok"`` carries a path and a trajectory."""

    status: PlanStatus
    """ok; unreachable (IK found no valid goal configuration); no_path (RRT-Connect ran out of
    budget, or the start is invalid); error (internal failure or worker crash); timeout (worker overrun)."""
    reason: str
    """Why, in words a person can act on (empty when ok)."""
    q_goal: np.ndarray | None = None
    """(7,) goal configuration [rad] from IK, when IK succeeded."""
    path: np.ndarray = field(default_factory=_empty_path)
    """(K, 7) joint waypoints [rad], start and goal included; (0, 7) unless ok."""
    trajectory: JointTrajectory | None = None
    """The timed path, when ok."""
    timings_ms: dict[str, float] = field(default_factory=dict)
    """Wall-clock [ms] of "environment" (octree of a new grid), "ik", "plan", "simplify", "recheck",
    "timing" and "total" (all of them, environment included); 0 when skipped. "total_cpu": the
    CPU time of the same [ms] (what "total" would be on an otherwise idle core)."""
    ik_status: str = ""
    """The IK's own status ("ok", "out_of_reach", "joint_limits", "in_collision", "invalid_goal"), or ""."""
    plan_method: PlanMethod = "none"
    """"direct" when the straight joint-space segment was free (no tree built), "rrt_connect" otherwise."""
    collision_checks: int = 0
    """Validity checks this request made (IK, planning, simplification, re-check)."""
    recheck_failures: int = 0
    """Candidate paths the dense re-check rejected in this request (a fallback was then used)."""

    @property
    def ok(self) -> bool:
        return self.status == "ok"

    @staticmethod
    def failure(
        status: PlanStatus,
        reason: str,
        *,
        ik_status: str = "",
        plan_method: PlanMethod = "none",
        recheck_failures: int = 0,
    ) -> PlanResult:
        assert status != "ok" and status in PLAN_STATUSES
        return PlanResult(
            status, reason, ik_status=ik_status, plan_method=plan_method, recheck_failures=recheck_failures
        )
