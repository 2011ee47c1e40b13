"""The in-process motion planner: PoseGoal -> IK -> joint path -> dense re-check -> timed trajectory.

Order (DESIGN section 3, "Motion"):

1. environment: the request's grid, padded by a voxel (``app.planning.padding``),
   is set on the arm's collision checker, unless it is the grid already set
   (same object and placement);
2. IK, seeded, with ``q_start`` as the first seed. No valid goal
   configuration -> "unreachable" at once with the IK's reason (no planner
   runs to a timeout on an unreachable goal);
3. the direct joint-space segment start -> goal, checked at the re-check
   density; if free, it is the path (``plan_method="direct"``, no tree);
   if not, the direct segments to other IK solutions of the goal (other
   elbow or wrist branches, ``PlannerSettings.direct_alternatives``),
   computed one at a time, nearest the start first, until one is free;
4. otherwise RRT-Connect (OMPL) within ``time_budget_s``, its goal tree rooted
   at the IK's solution and at every alternative of step 3 (one elbow branch
   is often boxed in by the body where another is open), its tree edges
   checked by the same dense segment check (an OMPL MotionValidator calling
   ours), then shortcutting within ``simplify_budget_s`` (shortcuts checked
   the same way); both budgets, and the IK's, are CPU time of the planning
   thread with a wall-clock cap of 4x (``app.budget``), so that a request
   gets the same search on a busy host as on a quiet one;
5. the dense re-check of the final path (``app.planning.recheck``: steps of
   at most 0.01 rad and 1 cm of gripper motion): every segment must have
   passed the dense check in this request's environment; segments already
   checked in steps 3-4 are not checked twice (``SegmentChecker``), so this
   step is usually quick. A path that fails is never returned: the
   unsimplified path is tried instead, else "no_path"; each rejection is
   counted in ``recheck_failures``;
6. time parameterisation within the velocity and acceleration limits.

A start that touches the padded grid is planned on the unpadded grid when it
is clear of that; a start inside the grid itself whose only contacts are the
gripper's, within the person's margin of the request's ``body_grid`` (the
person came closer to a gripper holding at them), is first backed out
(``app.planning.retreat``) and planned on from there; any other is refused.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field, replace

import numpy as np

from app.body.occupancy import OccupancyGrid
from app.budget import WALL_FACTOR
from app.errors import InvalidInputError
from app.geometry import Pose
from app.planning.ompl_rrt import rrt_connect
from app.planning.padding import pad_grid
from app.planning.recheck import RecheckSettings, SegmentChecker, gripper_position_fn
from app.planning.retreat import RetreatSettings, retreat
from app.planning.simplify import shortcut_path
from app.planning.trajectory import time_arm_path
from app.planning.types import TIMING_KEYS, PlanRequest, PlanResult
from app.robot.collision import CollisionChecker
from app.robot.ik import IKSettings, IKSolver
from app.robot.model import ArmModel, BaxterModel, default_baxter
from app.tasks.goals import PoseGoal


@dataclass(frozen=True)
class PlannerSettings:
    """How the planner searches and checks."""

    rrt_resolution_rad: float = 0.01
    """OMPL's own motion-check step (L2) [rad]; unused while motions go through the dense check."""
    rrt_range_rad: float | None = 1.0
    """Longest RRT-Connect extension [rad] (L2); None: OMPL's default, a fifth of the space's extent
    (~2.4 rad for Baxter). 1.0 needed ~20% fewer dense checks on the benchmark and gave shorter motions."""
    recheck: RecheckSettings = field(default_factory=RecheckSettings)
    """Density of the direct-segment check, of shortcuts and of the final re-check."""
    padding_voxels: int = 1
    """Voxels added around the request's grid for every check (``app.planning.padding``): covers
    what the arm can graze between dense samples. 0: check against the grid as given."""
    try_direct: bool = True
    """Try the straight joint-space segment before building trees."""
    direct_alternatives: int = 12
    """When the straight segment to the IK's solution collides: other IK solutions of the goal from
    this many seed-table entries (``IKSolver.alternatives``), whose straight segments are tried,
    nearest the start first, before building trees (0: none). On the benchmark 12 made every
    problem direct."""
    rrt_goal_roots: bool = True
    """Root RRT-Connect's goal tree at every IK solution found by the direct alternatives (their
    straight segments collided), not only at the first: near a person one elbow branch is often
    boxed in where another is open. On the hard benchmark (``bench planning --set hard``) this
    cut the tree search's tail (see README)."""
    ik_collision_retries: int = 2
    """IK runs with other seeds after one that found only colliding solutions ("in_collision"):
    beside the body the collision-free solutions can be a small patch that one run's random
    restarts miss (2 of 361 hard-benchmark goals, solved by a generous IK, came back unreachable).
    Goals out of reach fail at the IK's geometric precheck and are not retried."""
    ik: IKSettings = field(default_factory=IKSettings)
    """IK restarts and budget."""
    retreat: RetreatSettings = field(default_factory=RetreatSettings)
    """How the gripper backs out of the person's padded model when a request's start is in it
    (``app.planning.retreat``; only for requests that give ``body_grid``)."""


class _Clock:
    def __init__(self) -> None:
        self.t0 = time.perf_counter()
        self.cpu0 = time.thread_time()
        self.ms = dict.fromkeys(TIMING_KEYS, 0.0)

    def add(self, key: str, since: float) -> float:
        now = time.perf_counter()
        self.ms[key] += (now - since) * 1e3
        return now

    def done(self) -> dict[str, float]:
        self.ms["total"] = (time.perf_counter() - self.t0) * 1e3
        self.ms["total_cpu"] = (time.thread_time() - self.cpu0) * 1e3  # this thread's CPU time
        return dict(self.ms)


@dataclass
class _Env:
    grid: OccupancyGrid | None = None
    pose: tuple[float, ...] | None = None


class Planner:
    """Plans one arm at a time; caches a collision checker and an IK solver per arm."""

    def __init__(self, baxter: BaxterModel | None = None, settings: PlannerSettings | None = None):
        self.baxter = baxter or default_baxter()
        self.settings = settings or PlannerSettings()
        self._checkers: dict[str, CollisionChecker] = {}
        self._ik: dict[str, IKSolver] = {}
        self._env: dict[str, _Env] = {}
        self._retreat_checkers: dict[str, tuple[CollisionChecker, CollisionChecker]] = {}
        self.environment_builds = 0
        """How many times a grid was turned into an octree (cache misses)."""

    # --- per-arm objects -----------------------------------------------------------------------

    def checker(self, arm: str) -> CollisionChecker:
        if arm not in self._checkers:
            self._checkers[arm] = CollisionChecker(self.baxter, arm)
            self._env[arm] = _Env()
        return self._checkers[arm]

    def ik_solver(self, arm: str) -> IKSolver:
        if arm not in self._ik:
            self._ik[arm] = IKSolver(self.baxter.arm(arm), self.checker(arm), self.settings.ik)
        return self._ik[arm]

    def set_environment(self, arm: str, grid: OccupancyGrid | None, T_world_grid: Pose | None) -> bool:
        """Put the grid (padded) on the arm's checker; False when it was already there (no rebuild)."""
        checker = self.checker(arm)
        env = self._env[arm]
        pose = None if T_world_grid is None else tuple(T_world_grid.as_list())
        if grid is env.grid:
            if pose != env.pose:
                checker.set_environment_pose(T_world_grid or Pose())
                env.pose = pose
            return False
        padded = None if grid is None else pad_grid(grid, self.settings.padding_voxels)
        checker.set_environment(padded, T_world_grid)
        env.grid, env.pose = grid, pose
        self.environment_builds += 1
        return True

    def _set_other_arm(self, request: PlanRequest) -> None:
        q = request.other_arm_q
        checker = self.checker(request.arm)
        if q is None or np.array_equal(q, checker.other_arm_q):
            return
        _check_limits(self.baxter.arm(checker.other_arm), q, "other_arm_q")
        checker.set_other_arm(q)

    def preload(self, grid: OccupancyGrid | None, T_world_grid: Pose | None = None) -> None:
        """Set ``grid`` on every arm's checker now, so the next request for it does not build it."""
        for arm in list(self._checkers):
            self.set_environment(arm, grid, T_world_grid)

    def warm_up(self, arms: tuple[str, ...] = ("right", "left")) -> None:
        """Build each arm's checker and IK solver (seed table included); run one IK and checks.

        So that nothing is loaded (or compiled, the first time: numba's kernels) inside a request.
        """
        for arm in arms:
            solver = self.ik_solver(arm)
            model = self.baxter.arm(arm)
            self.checker(arm).is_valid(model.home)
            self.checker(arm).first_invalid(np.tile(model.home, (32, 1)))  # loads the batch kernel
            goal = PoseGoal(arm, model.gripper_pose(model.home), np.full(7, 0.01), "warm-up")
            solver.solve(goal, seed=0, q_hint=model.home)

    # --- planning ------------------------------------------------------------------------------

    def plan(self, request: PlanRequest, try_direct: bool | None = None) -> PlanResult:
        """Answer one request (raises :class:`InvalidInputError` for a start outside the joint limits)."""
        if not isinstance(request, PlanRequest):
            raise InvalidInputError(f"plan() needs a PlanRequest; got {type(request).__name__}")
        arm = self.baxter.arm(request.arm)
        _check_limits(arm, request.q_start, "q_start")
        clock = _Clock()
        checker = self.checker(request.arm)
        t = time.perf_counter()
        self._set_other_arm(request)
        self.set_environment(request.arm, request.grid, request.T_world_grid)
        clock.add("environment", t)
        checks0 = checker.checks
        direct = self.settings.try_direct if try_direct is None else try_direct
        if request.grid is not None and not checker.is_valid(request.q_start):
            result = self._plan_from_shell(request, clock, direct)
        else:
            result = self._plan(request, clock, direct)
        return replace(result, timings_ms=clock.done(), collision_checks=checker.checks - checks0)

    def _plan_from_shell(self, req: PlanRequest, clock: _Clock, try_direct: bool) -> PlanResult:
        """The start touches the padded grid. If it is clear of the grid itself (the person's safety
        margin intact, only the padding's voxel touched: an arm holding a sleeve at an arm that
        sways by a centimetre), plan this request on the unpadded grid; else back the gripper out
        of the margin first where that is safe (:meth:`_plan_backing_out`), or fail as always.

        The padding covers what the arm can graze between dense samples (about 1 cm); inside the
        grid's own margin (5 cm) that grazing still keeps the arm clear of the body.
        """
        checker = self.checker(req.arm)
        checker.set_environment(req.grid, req.T_world_grid)
        self._env[req.arm].grid = None  # the next request sets its padded grid again
        if not checker.is_valid(req.q_start):
            pairs = checker.collisions(req.q_start)
            self.set_environment(req.arm, req.grid, req.T_world_grid)
            return self._plan_backing_out(req, clock, try_direct, pairs)  # inside the grid itself
        result = self._plan(req, clock, try_direct)
        self.set_environment(req.arm, req.grid, req.T_world_grid)
        if result.ok:
            note = "started inside the padding's voxel: planned on the unpadded grid"
            result = replace(result, reason=(result.reason + "; " if result.reason else "") + note)
        return result

    def _plan_backing_out(
        self, req: PlanRequest, clock: _Clock, try_direct: bool, pairs: list[tuple[str, str]]
    ) -> PlanResult:
        """The start is inside the person's model (``pairs``: its contacts with the unpadded grid):
        with ``req.body_grid``, back the gripper out (``app.planning.retreat``) and plan onwards
        from there, one path; else no_path."""
        if req.body_grid is None:
            return self._plan(req, clock, try_direct)  # no_path: the start is in collision
        t = time.perf_counter()
        arm = self.baxter.arm(req.arm)
        body, near = self._body_checkers(req)
        seg = SegmentChecker(
            body.is_valid, gripper_position_fn(arm), self.settings.recheck, body.first_invalid
        )
        points = req.body_grid.points
        if req.T_world_grid is not None and req.body_grid.frame != "world":
            points = req.T_world_grid.transform_points(points)
        back = retreat(arm, self.checker(req.arm), body, near, req.q_start, pairs, points, seg.segment_free,
                       self.settings.retreat)  # fmt: skip
        clock.add("plan", t)
        if back.path is None:
            return PlanResult.failure("no_path", back.reason)
        onward = self._plan(replace(req, q_start=back.path[-1]), clock, try_direct)
        note = f"backed the gripper {back.length_m * 100:.0f} cm out of the person's padded model first"
        if not onward.ok:
            return replace(onward, reason=f"{onward.reason} ({note})")
        path = np.vstack([back.path[:-1], onward.path])
        ratio = req.speed_ratio if req.speed_ratio is not None else self.baxter.config.speed_ratio
        traj = time_arm_path(arm, path, ratio)
        return replace(onward, path=path, trajectory=traj, reason=note)

    def _body_checkers(self, req: PlanRequest) -> tuple[CollisionChecker, CollisionChecker]:
        """Checkers of the request's true body, and of it grown by the margin (built on first use)."""
        assert req.body_grid is not None
        if req.arm not in self._retreat_checkers:
            pair = (CollisionChecker(self.baxter, req.arm), CollisionChecker(self.baxter, req.arm))
            self._retreat_checkers[req.arm] = pair
        body, near = self._retreat_checkers[req.arm]
        res = req.body_grid.resolution
        grow = math.ceil(self.settings.retreat.margin_m / res - 1e-9) + self.settings.padding_voxels
        grown = pad_grid(req.body_grid, grow, shell=False)  # covers the padded model's person part
        for c, g in ((body, req.body_grid), (near, grown)):
            c.set_other_arm(self.checker(req.arm).other_arm_q)
            c.set_environment(g, req.T_world_grid, keep_interior=c is near)  # near: a solid zone
        return body, near

    def _plan(self, req: PlanRequest, clock: _Clock, try_direct: bool) -> PlanResult:
        checker = self.checker(req.arm)
        if not checker.is_valid(req.q_start):
            pairs = ", ".join("/".join(p) for p in checker.collisions(req.q_start)[:4])
            return PlanResult.failure("no_path", f"the start configuration is in collision ({pairs})")
        t = time.perf_counter()
        ik = self.ik_solver(req.arm).solve(req.goal, seed=req.seed, q_hint=req.q_start)
        for k in range(self.settings.ik_collision_retries):
            if ik.status != "in_collision":
                break
            ik = self.ik_solver(req.arm).solve(req.goal, seed=req.seed + 7919 * (k + 1), q_hint=req.q_start)
        clock.add("ik", t)
        if ik.status != "ok":
            return PlanResult.failure(
                "unreachable", f"goal {req.goal.name!r}: {ik.message}", ik_status=ik.status
            )
        q_goal = np.array(ik.q, dtype=float)
        seg = self._segments(req.arm)
        result = self._direct(req, q_goal, seg, clock) if try_direct else None
        others: list[np.ndarray] = []  # other IK solutions whose straight segments collide
        if result is None and try_direct and self.settings.direct_alternatives > 0:
            result = self._direct_alternatives(req, q_goal, seg, clock, others)
            if result is not None:
                q_goal = result.path[-1].copy()
        if result is None:
            result = self._rrt(req, q_goal, seg, clock, tuple(others) if self.settings.rrt_goal_roots else ())
            if result.ok:
                q_goal = result.path[-1].copy()
        if not result.ok:
            return replace(result, q_goal=q_goal, ik_status=ik.status)
        t = time.perf_counter()
        ratio = req.speed_ratio if req.speed_ratio is not None else self.baxter.config.speed_ratio
        traj = time_arm_path(self.baxter.arm(req.arm), result.path, ratio)
        clock.add("timing", t)
        return replace(result, q_goal=q_goal, ik_status=ik.status, trajectory=traj)

    def _segments(self, arm: str) -> SegmentChecker:
        fk = gripper_position_fn(self.baxter.arm(arm))
        checker = self.checker(arm)
        return SegmentChecker(checker.is_valid, fk, self.settings.recheck, checker.first_invalid)

    def _direct(
        self, req: PlanRequest, q_goal: np.ndarray, seg: SegmentChecker, clock: _Clock
    ) -> PlanResult | None:
        t = time.perf_counter()
        free = seg.segment_free(req.q_start, q_goal)
        clock.add("plan", t)
        if not free:
            return None
        return PlanResult("ok", "", path=np.vstack([req.q_start, q_goal]), plan_method="direct")

    def _direct_alternatives(
        self,
        req: PlanRequest,
        q_tried: np.ndarray,
        seg: SegmentChecker,
        clock: _Clock,
        blocked: list[np.ndarray],
    ) -> PlanResult | None:
        """The first free straight segment to another IK solution of the goal, nearest first (or None).

        The solutions whose segments collide are appended to ``blocked`` (for RRT-Connect's goal tree).
        """
        t = time.perf_counter()
        alts = self.ik_solver(req.arm).alternatives(
            req.goal, self.settings.direct_alternatives, near=req.q_start, skip=(q_tried,)
        )
        while (q := next(alts, None)) is not None:
            clock.add("ik", t)
            result = self._direct(req, q, seg, clock)
            if result is not None:
                return result
            blocked.append(q)
            t = time.perf_counter()
        clock.add("ik", t)
        return None

    def _rrt(
        self,
        req: PlanRequest,
        q_goal: np.ndarray,
        seg: SegmentChecker,
        clock: _Clock,
        more_goals: tuple[np.ndarray, ...] = (),
    ) -> PlanResult:
        arm = self.baxter.arm(req.arm)
        t = time.perf_counter()
        rrt = rrt_connect(
            arm.lower, arm.upper, self.checker(req.arm).is_valid, req.q_start, q_goal, req.time_budget_s,
            req.seed, self.settings.rrt_resolution_rad, self.settings.rrt_range_rad, seg.segment_free,
            more_goals,
        )  # fmt: skip
        t = clock.add("plan", t)
        if not rrt.solved:
            spent = f"{req.time_budget_s:g} s of CPU time"
            if rrt.budget_hit == "wall":
                spent = f"{req.time_budget_s * WALL_FACTOR:g} s (the wall-clock cap: the host is busy)"
            return PlanResult.failure(
                "no_path",
                f"RRT-Connect found no collision-free path in {spent} ({rrt.status})",
                plan_method="rrt_connect",
            )
        simple = shortcut_path(rrt.path, seg.segment_free, req.simplify_budget_s, req.seed)
        t = clock.add("simplify", t)
        failures = 0
        for candidate in (simple.path, rrt.path):
            ok = seg.recheck(candidate).ok
            t = clock.add("recheck", t)
            if ok:
                return PlanResult(
                    "ok", "", path=candidate, plan_method="rrt_connect", recheck_failures=failures
                )
            failures += 1
        return PlanResult.failure(
            "no_path",
            "the path found failed the dense re-check (it passes too close to an obstacle)",
            plan_method="rrt_connect",
            recheck_failures=failures,
        )


def _check_limits(arm: ArmModel, q: np.ndarray, what: str) -> None:
    bad = [
        f"{name} = {v:.3f} (limits [{lo:.3f}, {hi:.3f}])"
        for name, v, lo, hi in zip(arm.joint_names, q, arm.lower, arm.upper, strict=True)
        if not lo - 1e-9 <= v <= hi + 1e-9
    ]
    if bad:
        raise InvalidInputError(f"{what} is outside the {arm.arm} arm's joint limits: {'; '.join(bad)}")
