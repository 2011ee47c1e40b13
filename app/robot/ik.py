"""Inverse kinematics of one Baxter arm for a :class:`PoseGoal` with per-dimension tolerances.

Method: damped least-squares Newton steps (:mod:`app.robot.ik_newton`) with
the position error clipped inside the goal's tolerance box (as TRAC-IK does),
joint limits enforced by clamping, and attempts from (1) the caller's hint
and the nearest entries of a precomputed seed table (:mod:`app.robot.seeds`),
skipping near-duplicates, in order of their gripper pose's distance to the
goal (a hint far from the goal, such as the home pose for a hat goal, would
cost a failing Newton run first), (2) seeded random configurations. An attempt
succeeds when the paper's test passes (``PoseGoal.is_satisfied_by``: every
dimension within its tolerance, q == -q); only then is the collision model
asked. A solution that collides is followed by attempts moved both ways along
its self-motion (the elbow's swivel, the one redundant degree of freedom):
near the person or Baxter's head the free solutions are often a small arc of
it. The first collision-free success is returned. Runs are reproducible for a
given ``seed`` unless the time budget cuts the search short (a CPU-time budget:
the same on a busy host as on a quiet one, up to its wall-clock cap).

Speed (``python -m app.robot.bench_ik``, the hat goal over 1.55-1.95 m people):
median ~0.3 ms CPU, 3 Newton steps; see that module for the protocol.

Failure reasons:
- ``out_of_reach``: the goal is farther from the shoulder than the arm is
  long (a geometric precheck, no iteration), or no attempt converged;
- ``joint_limits``: the best attempt converges once the limits are lifted;
- ``in_collision``: every solution found collides (robot or person).
``invalid_goal`` is reserved: malformed input raises :class:`InvalidInputError`.
"""

from __future__ import annotations

import itertools
import math
import time
from collections.abc import Iterator
from dataclasses import dataclass
from typing import Literal

import numpy as np
import pinocchio as pin

from app.budget import Budget
from app.errors import InvalidInputError
from app.geometry import Pose
from app.robot.collision import CollisionChecker
from app.robot.ik_newton import NewtonKernel, Target
from app.robot.model import ArmModel, default_baxter
from app.robot.seeds import SeedTable, load_seed_table, pose_features
from app.tasks.goals import PoseGoal

FIRST_TABLE_QUERY = 3  # seeds fetched from the table before the rest are needed
IKStatus = Literal["ok", "out_of_reach", "joint_limits", "in_collision", "invalid_goal"]


@dataclass(frozen=True)
class IKSettings:
    """How hard the solver tries."""

    max_restarts: int = 100
    """Attempts after the first one (table seeds and swivelled retries count as restarts)."""
    max_iterations: int = 25
    """Newton steps per attempt (an attempt that stops improving ends earlier)."""
    damping: float = 1e-4
    """lambda^2 of the damped least squares step [m^2]."""
    max_joint_step: float = 0.5  # [rad]
    """Largest change of any joint in one step."""
    time_budget_s: float = 0.05  # [s]
    """CPU-time limit of one solve (this thread's; capped at 4x in wall-clock time, ``app.budget``):
    ends the search early. Counted in CPU time so that a busy host searches as far as a quiet one."""
    table_seeds: int = 12
    """Nearest seed-table entries tried before random restarts (0: no table)."""
    table_size: int = 100_000
    """Configurations in the seed table (built once, cached on disk)."""
    swivel_retries: int = 3
    """After a colliding solution, attempts from it moved along the self-motion (elbow swivel)."""
    swivel_step: float = 0.4  # [rad]
    """Largest joint change of the first such move each way; later ones grow by this much."""
    distinct_seed: float = 0.3  # [rad]
    """Table seeds closer than this (max over joints) to one already tried are skipped."""
    position_margin: float = 0.5
    """The solver aims inside this fraction of the position tolerance box."""

    def __post_init__(self) -> None:
        counts = ("max_restarts", "max_iterations", "table_seeds", "table_size", "swivel_retries")
        for name in counts:
            v = getattr(self, name)
            if not isinstance(v, int) or v < 0 or (name == "max_iterations" and v == 0):
                raise InvalidInputError(f"IKSettings.{name} must be an integer >= 0 (iterations >= 1): {v!r}")
        for name in ("damping", "max_joint_step", "time_budget_s", "swivel_step", "position_margin"):
            v = getattr(self, name)
            if not (isinstance(v, (int, float)) and math.isfinite(v) and v > 0):
                raise InvalidInputError(f"IKSettings.{name} must be a positive number; got {v!r}")
        if self.position_margin > 1.0:
            raise InvalidInputError(f"IKSettings.position_margin must be in (0, 1]: {self.position_margin}")


@dataclass(frozen=True)
class IKResult:
    """Outcome of one IK query."""

    status: IKStatus
    """"ok", or why there is no solution."""
    q: np.ndarray | None
    """(7,) joint configuration [rad] when ok, else None."""
    errors: np.ndarray
    """(7,) |P_d - P*_d| of the best attempt (x y z [m], qx qy qz qw); inf if none was made."""
    iterations: int
    """Newton steps taken over all attempts."""
    restarts: int
    """Attempts after the first one."""
    elapsed_ms: float  # [ms]
    message: str = ""
    """Human-readable reason."""
    pose: Pose | None = None
    """Gripper pose (world) reached by ``q`` when ok."""

    @property
    def ok(self) -> bool:
        return self.status == "ok"


def _reach(arm: ArmModel) -> tuple[np.ndarray, float]:
    """Shoulder (s0 origin, base frame) and an upper bound of the gripper's distance from it [m]."""
    m = arm.model
    shoulder = np.array(m.jointPlacements[1].translation)
    links = sum(float(np.linalg.norm(m.jointPlacements[j].translation)) for j in range(2, m.njoints))
    return shoulder, links + float(np.linalg.norm(m.frames[arm.gripper_frame_id].placement.translation))


class IKSolver:
    """IK for one arm; collision-aware when given a :class:`CollisionChecker` for that arm."""

    def __init__(
        self,
        arm_model: ArmModel,
        checker: CollisionChecker | None = None,
        settings: IKSettings = IKSettings(),
        seed_table: SeedTable | None = None,
    ):
        if checker is not None and checker.arm_name != arm_model.arm:
            raise InvalidInputError(f"checker is for the {checker.arm_name} arm, IK for {arm_model.arm}")
        self.arm = arm_model
        self.checker = checker
        self.settings = settings
        s = settings
        self.kernel = NewtonKernel(arm_model, s.damping, s.max_joint_step, s.max_iterations)
        self.R_wb = arm_model.T_world_base.rotation
        self.p_wb = np.asarray(arm_model.T_world_base.position)
        self._base_turned = not np.allclose(self.R_wb, np.eye(3), atol=1e-12)  # Baxter's is not: skip R
        self._hints: dict[int | None, tuple[bytes, np.ndarray, np.ndarray]] = {}  # see _hint
        # the swivelled starts' steps along the self-motion, popped from the end: smallest move first
        steps = [sign * k * s.swivel_step for k in range(s.swivel_retries, 0, -1) for sign in (-1.0, 1.0)]
        self._swivel_steps = np.array(steps, dtype=float)
        self.shoulder, self.reach = _reach(arm_model)
        if seed_table is None and settings.table_seeds > 0:
            baxter = checker.baxter if checker is not None else default_baxter()
            seed_table = load_seed_table(baxter, arm_model, settings.table_size)
        self.table = seed_table
        if self.table is not None and settings.table_seeds > 0:  # load the compiled first attempt now,
            p, R, _ = self.kernel.placement(arm_model.home)  # not inside a timed solve (0.2 s to seconds)
            quat = np.array([0.0, 0.0, 0.0, 1.0])
            hint = (arm_model.home.copy(), self.kernel.features(arm_model.home))
            self._first_attempt(Target(p, R, quat, np.ones(3), np.full(4, 2.0), np.zeros(3)), hint)

    def solve(self, goal: PoseGoal, seed: int = 0, q_hint: np.ndarray | None = None) -> IKResult:
        """A collision-free configuration whose gripper pose satisfies ``goal``, or why there is none."""
        t0 = time.perf_counter()
        budget = Budget(self.settings.time_budget_s)  # CPU time of this thread, capped in wall time
        self._check(goal, q_hint)
        target = self._target(goal)
        if not self._within_reach(target):
            d = target.p - self.shoulder
            reach = f"the arm reaches {self.reach:.2f} m"
            msg = f"goal is {math.sqrt(d @ d):.2f} m from the {self.arm.arm} shoulder; {reach}"
            return self._fail("out_of_reach", goal, None, 0, 0, t0, msg)
        q, best_q, iterations, attempts, collided = self._search(target, seed, q_hint, budget, None)
        if q is not None:
            k = self.kernel
            pose = Pose.computed(k.position_world, k.quat_world)
            return IKResult("ok", q, k.errors.copy(), iterations, attempts - 1, _ms(t0), "solved", pose)
        if collided:
            msg = f"all {collided} solutions found collide (with the robot or the person)"
            return self._fail("in_collision", goal, best_q, iterations, attempts - 1, t0, msg)
        if best_q is not None:
            q_free, ok, _ = self.kernel.run(best_q, target, clamp=False)
            if ok and not self.arm.within_limits(q_free):
                msg = "the pose is reachable only outside the joint limits"
                return self._fail("joint_limits", goal, best_q, iterations, attempts - 1, t0, msg)
        msg = f"no solution within tolerance in {attempts} attempts (out of reach or too twisted)"
        return self._fail("out_of_reach", goal, best_q, iterations, attempts - 1, t0, msg)

    def find(
        self, target: Target, seed: int = 0, q_hint: np.ndarray | None = None, slot: int | None = None
    ) -> np.ndarray | None:
        """The ``q`` :meth:`solve` returns for the goal of ``target`` (:meth:`target_of`), or None
        where it fails: the same search, without checking the input again, the result's report
        or the diagnosis of a failure. For a caller that asks thousands of times and needs only
        the answer (the feasible set). ``slot``: which of the caller's goals this is; the hint's
        features are remembered per slot (a caller that alternates between goals, each with its
        own hint, would otherwise compute them for every call).
        """
        budget = Budget(self.settings.time_budget_s)
        if not self._within_reach(target):
            return None
        return self._search(target, seed, q_hint, budget, slot)[0]

    def target_of(self, position: np.ndarray, quat: np.ndarray, tolerance: np.ndarray) -> Target:
        """The kernel's target of a goal at ``position`` (3,), ``quat`` (4,) in world, ``tolerance`` (7,)."""
        tol = tolerance
        quat = np.array(quat, dtype=float)  # a writable copy: one compiled signature
        R_world = pin.Quaternion(quat).matrix()  # 20x faster than Pose.rotation
        p = position - self.p_wb
        if self._base_turned:
            p, R_world = self.R_wb.T @ p, self.R_wb.T @ R_world
        return Target(p=p, R=R_world, quat_world=quat, tol_p=tol[:3].copy(), tol_q=tol[3:].copy(),
                      box=self.settings.position_margin * tol[:3])  # fmt: skip

    def _within_reach(self, target: Target) -> bool:
        """The geometric precheck: the goal no farther from the shoulder than the arm reaches."""
        d = target.p - self.shoulder
        return math.sqrt(d @ d) <= self.reach + math.sqrt(target.tol_p @ target.tol_p)

    def _search(
        self, target: Target, seed: int, q_hint: np.ndarray | None, budget: Budget, slot: int | None
    ) -> tuple[np.ndarray | None, np.ndarray | None, int, int, int]:
        """The attempts (see the module): (collision-free solution or None, best attempt's q,
        Newton steps, attempts, colliding solutions found)."""
        s = self.settings
        iterations = attempts = collided = 0
        best_q, best_err = None, np.inf
        pending: list[np.ndarray] = []  # swivelled variants of a colliding solution, tried first
        hint = self._hint(q_hint, slot) if q_hint is not None else None
        first = self._first_attempt(target, hint)
        from_table = first is not None  # the first attempt started from the seeds' first
        seeds: Iterator[np.ndarray] | None = None  # made when the first attempt is not enough
        while True:
            from_swivel = bool(pending)
            if first is not None:
                (q, ok, it), first = first, None
            else:
                if pending:
                    q0 = pending.pop()
                else:
                    if seeds is None:
                        seeds = self._seeds(target, seed, hint)
                        if from_table:
                            seeds = itertools.islice(seeds, 1, None)  # the first attempt's seed
                    q0 = next(seeds)
                q, ok, it = self.kernel.run(q0, target)
            iterations += it + 1
            attempts += 1
            if ok:
                if self.checker is None or self.checker.is_valid(q):
                    return q, best_q, iterations, attempts, collided
                collided += 1
                if not from_swivel:
                    pending = self._swivelled(q)
            err = self.kernel.residual
            if err < best_err:
                best_q, best_err = q, err
            if attempts > s.max_restarts or budget.spent():
                return None, best_q, iterations, attempts, collided

    def alternatives(
        self, goal: PoseGoal, n: int, near: np.ndarray | None = None, skip: tuple[np.ndarray, ...] = ()
    ) -> Iterator[np.ndarray]:
        """Distinct collision-free solutions (7,) [rad] of ``goal`` from the ``n`` nearest table seeds.

        Other arm postures for the same pose (another elbow or wrist branch), for a caller that
        can use any of them, e.g. the planner looking for one whose straight joint-space line
        from the start is free. Lazy: each solution is computed when asked for, so a caller
        that stops at the first suitable one pays for no more. With ``near`` (7,) the seeds go
        in order of their largest joint difference from it, so the solutions come roughly
        nearest first (Newton moves a seed a few tenths of a radian at most); otherwise in
        order of their gripper pose's distance to the goal. Solutions within 1e-3 rad of one
        in ``skip`` or of an earlier one are left out. Deterministic; nothing without a seed
        table or a collision model. Bad input raises at the call, not at the first solution.
        """
        self._check(goal, near)
        if self.table is None or self.checker is None or n <= 0:
            return iter(())
        target = self._target(goal)
        seeds = list(self.table.nearest(pose_features(target.p, target.R), n))
        if near is not None:
            near = np.asarray(near, dtype=float)
            seeds.sort(key=lambda q: float(np.abs(q - near).max()))
        return self._solutions(target, seeds, [np.asarray(q, dtype=float) for q in skip])

    def _solutions(
        self, target: Target, seeds: list[np.ndarray], seen: list[np.ndarray]
    ) -> Iterator[np.ndarray]:
        checker = self.checker
        assert checker is not None  # alternatives() asks for none without a collision model
        for q0 in seeds:
            q, ok, _ = self.kernel.run(q0, target)
            if ok and not any(np.abs(q - o).max() < 1e-3 for o in seen) and checker.is_valid(q):
                seen.append(q)
                yield q

    # --- internals ----------------------------------------------------------------------------

    def _swivelled(self, q: np.ndarray) -> list[np.ndarray]:
        """Starts near q moved both ways along its self-motion: the same pose, the elbow elsewhere.

        A 7-joint arm holding a 6-D pose keeps one degree of freedom (the elbow's
        swivel); the nullspace of the Jacobian at q is its tangent. Steps of
        ``swivel_step`` x 1..``swivel_retries`` either way, nearest first; Newton
        brings each back onto the pose.
        """
        N = self.kernel.nullspace(q)
        w, v = np.linalg.eigh(N)
        t = v[:, -1]  # the self-motion's direction (eigenvalue 1 of the projector)
        t = t / max(float(np.abs(t).max()), 1e-9)
        moved = np.clip(q + self._swivel_steps[:, None] * t, self.arm.lower, self.arm.upper)
        return list(moved)

    def _first_attempt(
        self, target: Target, hint: tuple[np.ndarray, np.ndarray] | None
    ) -> tuple[np.ndarray, bool, int] | None:
        """The first attempt as :meth:`_seeds` would start it (hint or nearest table seed), in one
        compiled call (:meth:`NewtonKernel.first_from_table`): (q, satisfied, steps), or None
        without a table. Most solves end with it; the general loop goes on from there.
        """
        if self.table is None or self.settings.table_seeds <= 0:
            return None
        return self.kernel.first_from_table(self.table, target, hint)

    def _hint(self, q_hint: np.ndarray, slot: int | None = None) -> tuple[np.ndarray, np.ndarray]:
        """The hint within the limits and its gripper's seed features, remembered per slot.

        A planner passes its start as the hint, often the same (home) request after request;
        the feasible set a neighbouring placement's solution per goal (:meth:`find`'s slot).
        """
        key = np.asarray(q_hint, dtype=float).tobytes()
        known = self._hints.get(slot)
        if known is None or known[0] != key:
            hint = np.clip(np.asarray(q_hint, dtype=float), self.arm.lower, self.arm.upper)
            self._hints[slot] = known = (key, hint, self.kernel.features(hint))
        return known[1].copy(), known[2]

    def _check(self, goal: PoseGoal, q_hint: np.ndarray | None) -> None:
        if not isinstance(goal, PoseGoal):
            raise InvalidInputError(f"IK needs a PoseGoal, not {type(goal).__name__}")
        if goal.arm != self.arm.arm:
            raise InvalidInputError(f"goal {goal.name!r} is for the {goal.arm} arm, not {self.arm.arm}")
        if q_hint is not None:
            q = np.asarray(q_hint, dtype=float)
            if q.shape != (7,) or not np.isfinite(q).all():
                raise InvalidInputError(f"q_hint must be 7 finite joint values; got {q_hint!r}")

    def _target(self, goal: PoseGoal) -> Target:
        return self.target_of(goal.pose.position, goal.pose.quat, goal.tolerance)

    def _seeds(
        self, target: Target, seed: int, prepared: tuple[np.ndarray, np.ndarray] | None
    ) -> Iterator[np.ndarray]:
        """The caller's hint and the table's seeds, nearest gripper pose to the goal first; then random.

        A hint whose gripper is far from the goal (e.g. the planner's start, the home pose, for a
        goal above a head) costs a long failing Newton run; it goes after the table seeds that
        are nearer the goal, and a hint already at the goal still goes first.
        """
        lo, hi = self.arm.lower, self.arm.upper
        tried: list[np.ndarray] = []
        features = pose_features(target.p, target.R)
        hint, hint_d = None, np.inf
        if prepared is not None:
            hint, hint_features = prepared[0].copy(), prepared[1]
            e = hint_features - features
            hint_d = math.sqrt(float(e @ e))
        n = self.settings.table_seeds
        if self.table is not None and n > 0:
            first = min(n, FIRST_TABLE_QUERY)  # usually enough: the second query rarely runs
            distinct = self.settings.distinct_seed
            for d, q in self.table.nearest_scored(features, n, first):
                if hint is not None and hint_d <= d:
                    tried.append(hint)
                    hint = None
                    yield tried[-1]
                if tried and np.abs(np.asarray(tried) - q).max(axis=1).min() < distinct:
                    continue
                tried.append(q)
                yield q
        if hint is not None:
            yield hint
        rng = np.random.default_rng(seed)
        while True:
            yield rng.uniform(lo, hi)

    def _fail(
        self,
        status: IKStatus,
        goal: PoseGoal,
        q_best: np.ndarray | None,
        iterations: int,
        restarts: int,
        t0: float,
        message: str,
    ) -> IKResult:
        errors = goal.errors(self.arm.gripper_pose(q_best)) if q_best is not None else np.full(7, np.inf)
        return IKResult(status, None, errors, iterations, restarts, _ms(t0), message)


def _ms(t0: float) -> float:
    return 1e3 * (time.perf_counter() - t0)
