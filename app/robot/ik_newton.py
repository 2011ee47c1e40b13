"""The inner loop of IK: damped least-squares Newton steps towards a pose goal.

Kept apart from the solver's policy (seeds, restarts, collision checks) and
written for speed: the loop runs compiled (numba), on Baxter's arm as a chain
of seven revolute-z joints (``app.robot.batch_fk``): each step computes the
gripper's placement and its Jacobian (columns z_i x (p - o_i) and z_i, base
axes: pinocchio's LOCAL_WORLD_ALIGNED), the paper's tolerance test, the error,
a 6x6 Cholesky solve, the step limit and the joint-limit clamp, in ~1 us,
against ~20 us for the same step through pinocchio from Python.
``tests/robot/test_ik.py`` compares the kernel's kinematics with pinocchio's.

Error: position error with the part inside ``box`` removed (the solver aims
inside the tolerance box instead of at its centre, as TRAC-IK does), and the
orientation error ``log3(R_goal R^T)``, both in the base frame's axes to match
the Jacobian.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import pinocchio as pin
from numba import njit

from app.errors import ModelError
from app.robot.batch_fk import chain_arrays, chain_step, is_z_chain
from app.robot.model import ArmModel
from app.robot.seed_tree import _query
from app.robot.seeds import ORIENTATION_WEIGHT, SeedTable, pose_features

LWA = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED


@dataclass(frozen=True)
class Target:
    """A pose goal prepared for the kernel (base frame, tolerances split)."""

    p: np.ndarray  # (3,) [m] goal position in base
    R: np.ndarray  # (3, 3) goal orientation in base
    quat_world: np.ndarray  # (4,) goal quaternion (qx, qy, qz, qw) in world
    tol_p: np.ndarray  # (3,) [m]
    tol_q: np.ndarray  # (4,)
    box: np.ndarray  # (3,) [m] half extent of the box the solver aims into


class NewtonKernel:
    """DLS iterations on one arm's chain (7 revolute-z joints), compiled."""

    def __init__(self, arm: ArmModel, damping: float, max_joint_step: float, max_iterations: int):
        model = arm.model
        if not is_z_chain(model) or model.frames[arm.gripper_frame_id].parentJoint != model.njoints - 1:
            raise ModelError("the Newton kernel needs a chain of revolute-z joints ending at the gripper")
        self.model = model
        self.data = model.createData()
        self.fid = arm.gripper_frame_id
        # Writable float copies throughout: the compiled kernel has one signature (a read-only array,
        # e.g. one unpickled differently, would make numba compile another, for seconds).
        self.lower, self.upper = np.array(arm.lower, dtype=float), np.array(arm.upper, dtype=float)
        self.lam = float(damping)
        self.max_step = float(max_joint_step)
        self.max_iterations = int(max_iterations)
        self.patience = 3  # steps without a 10% error decrease before an attempt is abandoned
        self._Rj, self._tj = chain_arrays(model)
        tip = model.frames[self.fid].placement
        self._R_tip, self._t_tip = tip.rotation.copy(), tip.translation.copy()
        self.R_wb = np.array(arm.T_world_base.rotation, dtype=float)
        self.p_wb = np.array(arm.T_world_base.position, dtype=float)
        self.errors = np.zeros(7)
        """Per-dimension errors (world) of the last satisfying pose found by :meth:`run`."""
        self.position_world = np.zeros(3)  # [m] gripper position of that pose, world
        self.quat_world = np.array([0.0, 0.0, 0.0, 1.0])  # its quaternion, sign as the goal's
        self.residual = np.inf
        """Squared error (clipped position [m^2] + rotation [rad^2]) at the last step of :meth:`run`."""
        self._no_hint, self._no_hint_features = np.zeros(7), np.zeros(9)
        self._eye7, self._lam_eye6 = np.eye(7), self.lam * np.eye(6)  # nullspace's constants
        self._seed_d, self._seed_i = np.full(1, np.inf), np.full(1, -1, dtype=np.int64)
        # Load (or, the first time on a machine, compile) the kernel now, not inside a timed solve:
        # that takes 0.2 s to seconds, and a solve's time budget is milliseconds.
        home = np.clip(np.zeros(7), self.lower, self.upper)
        p, R, _ = self.placement(home)
        self.run(home, Target(p, R, np.array([0.0, 0.0, 0.0, 1.0]), np.ones(3), np.full(4, 2.0), np.zeros(3)))

    def run(self, q: np.ndarray, t: Target, clamp: bool = True) -> tuple[np.ndarray, bool, int]:
        """Iterate from q (copied); returns (q, satisfied, steps taken)."""
        q, ok, it, residual = _newton(
            np.array(q, dtype=float), self._Rj, self._tj, self._R_tip, self._t_tip, self.lower, self.upper,
            t.p, t.R, t.quat_world, t.tol_p, t.tol_q, t.box, self.R_wb, self.p_wb, self.lam, self.max_step,
            self.max_iterations, self.patience, clamp, self.errors, self.position_world, self.quat_world,
        )  # fmt: skip
        self.residual = residual
        return q, ok, it

    def first_from_table(
        self, table: SeedTable, t: Target, hint: tuple[np.ndarray, np.ndarray] | None
    ) -> tuple[np.ndarray, bool, int]:
        """One attempt from the hint or the table's nearest seed, whichever is nearer the goal.

        The rule of ``IKSolver._seeds`` for its first seed (the hint when its features are no
        farther from the goal's than the nearest table entry; the generator's first query fetches
        more, but only the nearest decides: it is looked for within the hint's distance), the seed
        lookup (:mod:`app.robot.seed_tree`) and :meth:`run` in one compiled call: a solve that
        ends with its first attempt pays one call instead of a dozen numpy ones.
        """
        tree = table.tree
        assert tree is not None  # a table in use has its tree (built or loaded with it)
        hint_q, hint_f = hint if hint is not None else (self._no_hint, self._no_hint_features)
        q = np.empty(7)
        seeds_d, seeds_i = self._seed_d, self._seed_i  # the nearest only (reset by the kernel)
        ok, it, residual = _first_from_table(
            *tree.kernel_arrays(), table.q, tree.order,
            hint_q, hint_f, hint is not None, seeds_d, seeds_i, q,
            self._Rj, self._tj, self._R_tip, self._t_tip, self.lower, self.upper,
            t.p, t.R, t.quat_world, t.tol_p, t.tol_q, t.box, self.R_wb, self.p_wb, self.lam, self.max_step,
            self.max_iterations, self.patience, True, self.errors, self.position_world, self.quat_world,
        )  # fmt: skip
        self.residual = residual
        return q, ok, it

    def placement(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Gripper position (3,), rotation (3, 3) and LOCAL_WORLD_ALIGNED Jacobian (6, 7), base frame."""
        p, R, J = np.zeros(3), np.zeros((3, 3)), np.zeros((6, 7))
        _kinematics(np.asarray(q, dtype=float), self._Rj, self._tj, self._R_tip, self._t_tip, p, R, J)
        return p, R, J

    def features(self, q: np.ndarray) -> np.ndarray:
        """(9,) seed-table features (:func:`app.robot.seeds.pose_features`) of the gripper pose at q."""
        p, R, _ = self.placement(q)
        return pose_features(p, R)

    def nullspace(self, q: np.ndarray) -> np.ndarray:
        """(7, 7) projector on the joint motions that leave the gripper pose unchanged at q (self-motion)."""
        J = self.placement(q)[2]
        N: np.ndarray = self._eye7 - J.T @ np.linalg.solve(J @ J.T + self._lam_eye6, J)
        return N


# --- the compiled kernel --------------------------------------------------------------------------


@njit(cache=True)
def _kinematics(q, Rj, tj, R_tip, t_tip, p_out, R_out, J):  # type: ignore[no-untyped-def]  # numba types it; pragma: no cover
    """Gripper position, rotation and Jacobian (base axes) of the z-joint chain at q, into the outputs."""
    n = q.shape[0]
    R = np.eye(3)
    T = np.empty((3, 3))
    p = np.zeros(3)
    axes = np.empty((n, 3))
    origins = np.empty((n, 3))
    for j in range(n):
        chain_step(R, p, T, Rj, tj, j, q[j])
        for r in range(3):
            axes[j, r] = R[r, 2]
            origins[j, r] = p[r]
    for r in range(3):
        p_out[r] = p[r] + R[r, 0] * t_tip[0] + R[r, 1] * t_tip[1] + R[r, 2] * t_tip[2]
        for k in range(3):
            R_out[r, k] = R[r, 0] * R_tip[0, k] + R[r, 1] * R_tip[1, k] + R[r, 2] * R_tip[2, k]
    for j in range(n):
        z0, z1, z2 = axes[j, 0], axes[j, 1], axes[j, 2]
        d0, d1, d2 = p_out[0] - origins[j, 0], p_out[1] - origins[j, 1], p_out[2] - origins[j, 2]
        J[0, j] = z1 * d2 - z2 * d1
        J[1, j] = z2 * d0 - z0 * d2
        J[2, j] = z0 * d1 - z1 * d0
        J[3, j], J[4, j], J[5, j] = z0, z1, z2


@njit(cache=True)
def _quaternion(R, out):  # type: ignore[no-untyped-def]  # numba types it; pragma: no cover
    """(x, y, z, w) of rotation R into out: Eigen's (Shepperd's) method, as pinocchio's Quaternion(R)."""
    t = R[0, 0] + R[1, 1] + R[2, 2]
    if t > 0.0:
        s = math.sqrt(t + 1.0)
        out[3] = 0.5 * s
        s = 0.5 / s
        out[0] = (R[2, 1] - R[1, 2]) * s
        out[1] = (R[0, 2] - R[2, 0]) * s
        out[2] = (R[1, 0] - R[0, 1]) * s
        return
    i = 0
    if R[1, 1] > R[0, 0]:
        i = 1
    if R[2, 2] > R[i, i]:
        i = 2
    j = (i + 1) % 3
    k = (j + 1) % 3
    s = math.sqrt(R[i, i] - R[j, j] - R[k, k] + 1.0)
    out[i] = 0.5 * s
    s = 0.5 / s
    out[3] = (R[k, j] - R[j, k]) * s
    out[j] = (R[j, i] + R[i, j]) * s
    out[k] = (R[k, i] + R[i, k]) * s


@njit(cache=True)
def _log3(R, c, out):  # type: ignore[no-untyped-def]  # numba types it; pragma: no cover
    """Rotation vector of R (axis times angle in [0, pi]) into out, through its quaternion (c: scratch)."""
    _quaternion(R, c)
    if c[3] < 0.0:
        c[:] = -c
    v = math.sqrt(c[0] * c[0] + c[1] * c[1] + c[2] * c[2])
    f = 2.0 * math.atan2(v, c[3]) / v if v > 1e-12 else 2.0 / c[3]  # theta / sin(theta / 2)
    out[0], out[1], out[2] = f * c[0], f * c[1], f * c[2]


@njit(cache=True)
def _solve_spd(A, b, x):  # type: ignore[no-untyped-def]  # numba types it; pragma: no cover
    """x = A^-1 b for a symmetric positive definite A (n, n), by Cholesky (A is overwritten)."""
    n = A.shape[0]
    for j in range(n):
        d = A[j, j]
        for k in range(j):
            d -= A[j, k] * A[j, k]
        d = math.sqrt(d)
        A[j, j] = d
        for i in range(j + 1, n):
            v = A[i, j]
            for k in range(j):
                v -= A[i, k] * A[j, k]
            A[i, j] = v / d
    for i in range(n):
        v = b[i]
        for k in range(i):
            v -= A[i, k] * x[k]
        x[i] = v / A[i, i]
    for i in range(n - 1, -1, -1):
        v = x[i]
        for k in range(i + 1, n):
            v -= A[k, i] * x[k]
        x[i] = v / A[i, i]


@njit(cache=True)
def _newton(  # type: ignore[no-untyped-def]  # numba types it
    q, Rj, tj, R_tip, t_tip, lo, hi, p_t, R_t, q_t, tol_p, tol_q, box, R_wb, p_wb, lam, max_step,
    max_iterations, patience, clamp, errors, position_world, quat_world,
):  # pragma: no cover (compiled)  # fmt: skip
    """The DLS loop on q (modified in place); returns (q, satisfied, steps, last squared error)."""
    n = q.shape[0]
    p, R, J = np.zeros(3), np.zeros((3, 3)), np.zeros((6, n))
    e, c, qe, w, dq = np.zeros(6), np.zeros(4), np.zeros(4), np.zeros(6), np.zeros(n)
    A = np.zeros((6, 6))
    best, stalled, residual = np.inf, 0, np.inf
    for it in range(max_iterations):
        _kinematics(q, Rj, tj, R_tip, t_tip, p, R, J)
        ep = p_t - p
        ep_w = R_wb @ ep
        if abs(ep_w[0]) <= tol_p[0] and abs(ep_w[1]) <= tol_p[1] and abs(ep_w[2]) <= tol_p[2]:
            _quaternion(R_wb @ R, c)
            if c[0] * q_t[0] + c[1] * q_t[1] + c[2] * q_t[2] + c[3] * q_t[3] < 0.0:
                c[:] = -c
            if (np.abs(c - q_t) <= tol_q).all():
                errors[:3] = np.abs(ep_w)
                errors[3:] = np.abs(c - q_t)
                position_world[:] = R_wb @ p + p_wb
                quat_world[:] = c
                return q, True, it, residual
        for i in range(3):
            e[i] = ep[i] - min(max(ep[i], -box[i]), box[i])
        _log3(R_t @ R.T, qe, w)
        e[3], e[4], e[5] = w[0], w[1], w[2]
        err = float(e @ e)
        residual = err
        if err < 0.81 * best:
            best, stalled = err, 0
        else:
            stalled += 1
            if stalled >= patience:  # stuck (joint limits, singularity): let the caller restart
                return q, False, it, residual
        A[:, :] = J @ J.T
        for i in range(6):
            A[i, i] += lam
        _solve_spd(A, e, w)
        dq[:] = J.T @ w
        m = np.abs(dq).max()
        if m > max_step:
            dq *= max_step / m
        q += dq
        if clamp:
            for i in range(n):
                q[i] = min(max(q[i], lo[i]), hi[i])
    return q, False, max_iterations, residual


@njit(cache=True)
def _first_from_table(  # type: ignore[no-untyped-def]  # numba types it
    data, dims, values, start, depth, table_q, order, hint, hint_features, use_hint, seeds_d, seeds_i, q,
    Rj, tj, R_tip, t_tip, lo, hi, p_t, R_t, q_t, tol_p, tol_q, box, R_wb, p_wb, lam, max_step,
    max_iterations, patience, clamp, errors, position_world, quat_world,
):  # pragma: no cover (compiled)  # fmt: skip
    """Seed features of the goal, its nearest table seeds, the first seed, its Newton run (into q)."""
    x = np.empty(9)  # app.robot.seeds.pose_features: position, weighted x and z axes
    for r in range(3):
        x[r] = p_t[r]
        x[3 + r] = ORIENTATION_WEIGHT * R_t[r, 0]
        x[6 + r] = ORIENTATION_WEIGHT * R_t[r, 2]
    # Only the nearest seed matters, and only when it is strictly nearer than the hint (the
    # generator's test, in squared distances): with a hint the search is bounded by the hint's
    # distance, so that a hint near the goal (a neighbouring placement's solution) prunes
    # nearly all of the tree. The same seed as an unbounded search's nearest, or none: the hint.
    seeds_d[0], seeds_i[0] = np.inf, -1
    if use_hint:
        s = 0.0
        for j in range(9):
            e = hint_features[j] - x[j]
            s += e * e
        seeds_d[0] = s
    _query(data, dims, values, start, depth, x, seeds_d, seeds_i)
    if use_hint and seeds_i[0] < 0:
        q[:] = hint
    else:
        q[:] = table_q[order[seeds_i[0]]]
    q, ok, it, residual = _newton(
        q, Rj, tj, R_tip, t_tip, lo, hi, p_t, R_t, q_t, tol_p, tol_q, box, R_wb, p_wb, lam, max_step,
        max_iterations, patience, clamp, errors, position_world, quat_world,
    )  # fmt: skip
    return ok, it, residual
