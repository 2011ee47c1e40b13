"""Inverse kinematics of one Baxter arm for a :class:`PoseGoal` with per-dimension tolerances.

Method: damped least squares (Levenberg-Marquardt style) Newton steps on the
gripper pose error, with the position error clipped inside the goal's
tolerance box (as TRAC-IK does, to gain freedom), joint limits enforced by
clamping, and restarts from (1) a caller's hint, (2) the nearest entries of a
precomputed seed table (:mod:`app.robot.seeds`), (3) seeded random
configurations. An attempt succeeds when the paper's test passes
(``PoseGoal.is_satisfied_by``: every dimension within its tolerance, q == -q);
only then is the collision model asked. The first collision-free success is
returned; runs are reproducible for a given ``seed`` (unless the time budget
cuts the search short).

Failure reasons: ``out_of_reach`` (a geometric precheck: the goal is farther
from the shoulder than the arm's length, answered without iterating; or no
attempt converged), ``joint_limits`` (the pose is solvable only outside the
joint limits), ``in_collision`` (every solution found collides).
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from typing import Literal

import numpy as np
import pinocchio as pin

from app.errors import InvalidInputError
from app.geometry import Pose
from app.goals import PoseGoal
from app.robot.collision import CollisionChecker
from app.robot.model import ArmModel, default_baxter
from app.robot.seeds import SeedTable, load_seed_table, pose_features

IKStatus = Literal["ok", "out_of_reach", "joint_limits", "in_collision", "invalid_goal"]
LWA = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED


@dataclass(frozen=True)
class IKSettings:
    """How hard the solver tries."""

    max_restarts: int = 60
    """Attempts after the first one (table seeds count as restarts)."""
    max_iterations: int = 30
    """Newton steps per attempt."""
    damping: float = 1e-4
    """lambda^2 of the damped least squares step [m^2]."""
    step: float = 1.0
    """Fraction of the Newton step taken."""
    max_joint_step: float = 0.5  # [rad]
    """Largest change of any joint in one step."""
    time_budget_s: float = 0.1  # [s]
    """Wall-clock limit of one solve (ends the search early: results then depend on timing)."""
    table_seeds: int = 6
    """Nearest seed-table entries tried before random restarts (0: no table)."""
    table_size: int = 20000
    """Configurations in the seed table."""
    position_margin: float = 0.5
    """The solver aims inside this fraction of the position tolerance box."""


@dataclass(frozen=True)
class IKResult:
    """Outcome of one IK query."""

    status: IKStatus
    """"ok", or why there is no solution."""
    q: np.ndarray | None
    """(7,) joint configuration [rad] when ok, else None."""
    errors: np.ndarray
    """(7,) |P_d - P*_d| of the best attempt (x y z [m], qx qy qz qw)."""
    iterations: int
    """Newton steps taken over all attempts."""
    restarts: int
    """Attempts after the first one."""
    elapsed_ms: float  # [ms]
    message: str = ""
    """Human-readable reason."""
    pose: Pose | None = field(default=None)
    """Gripper pose reached by ``q`` (world) when ok."""

    @property
    def ok(self) -> bool:
        return self.status == "ok"


def _reach(arm: ArmModel) -> tuple[np.ndarray, float]:
    """Shoulder (s0 origin, base frame) and an upper bound of the gripper's distance from it [m]."""
    m = arm.model
    shoulder = np.array(m.jointPlacements[1].translation)
    links = sum(float(np.linalg.norm(m.jointPlacements[j].translation)) for j in range(2, m.njoints))
    grip = float(np.linalg.norm(m.frames[arm.gripper_frame_id].placement.translation))
    return shoulder, links + grip


class IKSolver:
    """IK for one arm; optionally collision-aware through a :class:`CollisionChecker`."""

    def __init__(
        self,
        arm_model: ArmModel,
        checker: CollisionChecker | None = None,
        settings: IKSettings = IKSettings(),
        seed_table: SeedTable | None = None,
    ):
        if checker is not None and checker.arm_name != arm_model.arm:
            raise InvalidInputError(
                f"collision checker is for the {checker.arm_name} arm, IK for {arm_model.arm}"
            )
        self.arm = arm_model
        self.checker = checker
        self.settings = settings
        self.model = arm_model.model
        self.data = self.model.createData()
        self.fid = arm_model.gripper_frame_id
        self.lower, self.upper = arm_model.lower, arm_model.upper
        self.R_wb = arm_model.T_world_base.rotation
        self.p_wb = np.asarray(arm_model.T_world_base.position)
        self.shoulder, self.reach = _reach(arm_model)
        if seed_table is None and settings.table_seeds > 0:
            baxter = checker.baxter if checker is not None else default_baxter()
            seed_table = load_seed_table(baxter, arm_model, settings.table_size)
        self.table = seed_table

    # --- public -------------------------------------------------------------------------------

    def solve(self, goal: PoseGoal, seed: int = 0, q_hint: np.ndarray | None = None) -> IKResult:
        t0 = time.perf_counter()
        self._check(goal, q_hint)
        s = self.settings
        p_t = self.R_wb.T @ (goal.pose.position - self.p_wb)  # goal in base frame
        R_t = self.R_wb.T @ goal.pose.rotation
        tol = goal.tolerance
        dist = float(np.linalg.norm(p_t - self.shoulder))
        if dist > self.reach + float(np.linalg.norm(tol[:3])):
            return self._fail(
                "out_of_reach",
                goal,
                None,
                0,
                0,
                t0,
                f"goal is {dist:.2f} m from the {self.arm.arm} shoulder; the arm reaches {self.reach:.2f} m",
            )
        q_goal = np.asarray(goal.pose.quat)
        box = s.position_margin * tol[:3]
        iterations = attempts = collided = 0
        best_q, best_score = None, np.inf
        for q0 in self._seeds(p_t, R_t, seed, q_hint):
            q, ok, it = self._newton(q0, p_t, R_t, q_goal, tol, box, clamp=True)
            iterations += it
            attempts += 1
            if ok:
                if self.checker is None or self.checker.is_valid(q):
                    pose = self.arm.gripper_pose(q)
                    if goal.is_satisfied_by(pose):  # the paper's test, once more, in world
                        return IKResult(
                            "ok", q, goal.errors(pose), iterations, attempts - 1, _ms(t0), "solved", pose
                        )
                collided += 1
            score = self._score(q, goal)
            if score < best_score:
                best_q, best_score = q, score
            if attempts > s.max_restarts or time.perf_counter() - t0 > s.time_budget_s:
                break
        if collided:
            msg = f"all {collided} solutions found collide (with the robot or the person)"
            return self._fail("in_collision", goal, best_q, iterations, attempts - 1, t0, msg)
        if self._solvable_beyond_limits(best_q, p_t, R_t, q_goal, tol, box):
            msg = "the pose is reachable only outside the joint limits"
            return self._fail("joint_limits", goal, best_q, iterations, attempts - 1, t0, msg)
        msg = f"no solution within tolerance after {attempts} attempts (out of reach or too twisted)"
        return self._fail("out_of_reach", goal, best_q, iterations, attempts - 1, t0, msg)

    # --- internals ----------------------------------------------------------------------------

    def _check(self, goal: PoseGoal, q_hint: np.ndarray | None) -> None:
        if not isinstance(goal, PoseGoal):
            raise InvalidInputError(f"IK needs a PoseGoal; got {type(goal).__name__}")
        if goal.arm != self.arm.arm:
            raise InvalidInputError(
                f"goal {goal.name!r} is for the {goal.arm} arm; this solver is for {self.arm.arm}"
            )
        if q_hint is not None:
            q = np.asarray(q_hint, dtype=float)
            if q.shape != (7,) or not np.all(np.isfinite(q)):
                raise InvalidInputError(f"q_hint must be 7 finite joint values; got {q_hint!r}")

    def _seeds(self, p_t: np.ndarray, R_t: np.ndarray, seed: int, q_hint: np.ndarray | None):
        if q_hint is not None:
            yield np.clip(np.asarray(q_hint, dtype=float), self.lower, self.upper)
        if self.table is not None and self.settings.table_seeds > 0:
            yield from self.table.nearest(pose_features(p_t, R_t), self.settings.table_seeds)
        rng = np.random.default_rng(seed)
        while True:
            yield rng.uniform(self.lower, self.upper)

    def _newton(self, q, p_t, R_t, q_goal, tol, box, clamp: bool):
        """Damped least-squares steps from q; returns (q, success, iterations)."""
        s = self.settings
        model, data, fid = self.model, self.data, self.fid
        lam = s.damping * np.eye(6)
        R_wb, identity = self.R_wb, bool(np.allclose(self.R_wb, np.eye(3)))
        e = np.empty(6)
        q = q.copy()
        for it in range(1, s.max_iterations + 1):
            J = pin.computeFrameJacobian(model, data, q, fid, LWA)
            M = data.oMf[fid]
            ep = p_t - M.translation
            R = M.rotation
            if np.all(np.abs(ep) <= tol[:3]):
                qa = pin.Quaternion(R if identity else R_wb @ R).coeffs()
                if np.dot(qa, q_goal) < 0:
                    qa = -qa
                if np.all(np.abs(qa - q_goal) <= tol[3:]):
                    return q, True, it - 1
            e[:3] = ep - np.clip(ep, -box, box)
            e[3:] = pin.log3(R_t @ R.T)
            dq = J.T @ np.linalg.solve(J @ J.T + lam, e)
            m = np.max(np.abs(dq))
            if m > s.max_joint_step:
                dq *= s.max_joint_step / m
            q += s.step * dq
            if clamp:
                np.clip(q, self.lower, self.upper, out=q)
        return q, False, s.max_iterations

    def _score(self, q: np.ndarray, goal: PoseGoal) -> float:
        return float(np.max(goal.errors(self.arm.gripper_pose(q)) / goal.tolerance))

    def _solvable_beyond_limits(self, q, p_t, R_t, q_goal, tol, box) -> bool:
        if q is None:
            return False
        q_free, ok, _ = self._newton(q, p_t, R_t, q_goal, tol, box, clamp=False)
        return ok and not self.arm.within_limits(q_free)

    def _fail(self, status, goal, q_best, iterations, restarts, t0, message) -> IKResult:
        errors = goal.errors(self.arm.gripper_pose(q_best)) if q_best is not None else np.full(7, np.inf)
        return IKResult(status, None, errors, iterations, restarts, _ms(t0), message)


def _ms(t0: float) -> float:
    return 1e3 * (time.perf_counter() - t0)
