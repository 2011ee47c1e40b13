"""The inner loop of IK: damped least-squares Newton steps towards a pose goal.

Kept apart from the solver's policy (seeds, restarts, collision checks) and
written for speed: every numpy call on a 6-vector costs ~1 us in Python, so
the loop does the minimum per step (~20 us): one pinocchio call for the
frame's Jacobian and placement, the paper's tolerance test, the error, one
6x6 Cholesky solve (eigenpy, 3x faster than ``np.linalg.solve`` here),
a step limit and the joint-limit clamp.

Error: position error with the part inside ``box`` removed (the solver aims
inside the tolerance box instead of at its centre, as TRAC-IK does), and the
orientation error ``log3(R_goal R^T)``, both in the base frame's axes to match
the LOCAL_WORLD_ALIGNED Jacobian.
"""

from __future__ import annotations

from dataclasses import dataclass

import eigenpy
import numpy as np
import pinocchio as pin

from app.robot.model import ArmModel
from app.robot.seeds import pose_features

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
    """DLS iterations on one arm's reduced model (its own pinocchio Data)."""

    def __init__(self, arm: ArmModel, damping: float, max_joint_step: float, max_iterations: int):
        self.model = arm.model
        self.data = arm.model.createData()
        self.fid = arm.gripper_frame_id
        self.lower, self.upper = arm.lower, arm.upper
        self.lam = damping * np.eye(6)
        self._llt = eigenpy.LLT(6)  # reused: allocating one per step costs a microsecond
        self.max_step = max_joint_step
        self.max_iterations = max_iterations
        self.patience = 3  # steps without a 10% error decrease before an attempt is abandoned
        R_wb = arm.T_world_base.rotation
        self.R_wb = None if np.allclose(R_wb, np.eye(3)) else R_wb  # None: base axes = world axes
        self.errors = np.zeros(7)
        """Per-dimension errors (world) of the last satisfying pose found by :meth:`run`."""
        self.position_world = np.zeros(3)  # [m] gripper position of that pose, world
        self.quat_world = np.array([0.0, 0.0, 0.0, 1.0])  # its quaternion, sign as the goal's
        self.p_wb = np.asarray(arm.T_world_base.position)
        self.residual = np.inf
        """Squared error (clipped position [m^2] + rotation [rad^2]) at the last step of :meth:`run`."""

    def run(self, q: np.ndarray, t: Target, clamp: bool = True) -> tuple[np.ndarray, bool, int]:
        """Iterate from q (copied); returns (q, satisfied, steps taken)."""
        model, data, fid, lam, R_wb = self.model, self.data, self.fid, self.lam, self.R_wb
        lo, hi, max_step = self.lower, self.upper, self.max_step
        p_t, R_t, q_t, tol_p, tol_q, box = t.p, t.R, t.quat_world, t.tol_p, t.tol_q, t.box
        compute_jacobian, log3, quaternion = pin.computeFrameJacobian, pin.log3, pin.Quaternion
        llt, maximum, minimum = self._llt, np.maximum, np.minimum
        nbox = -box
        q = q.copy()
        e = np.empty(6)
        self.residual = np.inf
        best, stalled = np.inf, 0
        for it in range(self.max_iterations):
            J = compute_jacobian(model, data, q, fid, LWA)
            M = data.oMf[fid]
            ep = p_t - M.translation
            R = M.rotation
            ep_w = ep if R_wb is None else R_wb @ ep
            if (abs(ep_w) <= tol_p).all():
                c = quaternion(R if R_wb is None else R_wb @ R).coeffs()
                if c @ q_t < 0:
                    c = -c
                if (abs(c - q_t) <= tol_q).all():
                    self.errors[:3] = abs(ep_w)
                    self.errors[3:] = abs(c - q_t)
                    p = M.translation
                    self.position_world[:] = (p if R_wb is None else R_wb @ p) + self.p_wb
                    self.quat_world[:] = c
                    return q, True, it
            e[:3] = ep - minimum(maximum(ep, nbox), box)
            e[3:] = log3(R_t @ R.T)
            err = e @ e
            self.residual = err
            if err < 0.81 * best:
                best, stalled = err, 0
            else:
                stalled += 1
                if stalled >= self.patience:  # stuck (joint limits, singularity): let the caller restart
                    return q, False, it
            llt.compute(J @ J.T + lam)
            dq = J.T @ llt.solve(e)
            m = abs(dq).max()
            if m > max_step:
                dq *= max_step / m
            q += dq
            if clamp:
                maximum(q, lo, out=q)
                minimum(q, hi, out=q)
        return q, False, self.max_iterations

    def features(self, q: np.ndarray) -> np.ndarray:
        """(9,) seed-table features (:func:`app.robot.seeds.pose_features`) of the gripper pose at q."""
        pin.forwardKinematics(self.model, self.data, q)
        M = pin.updateFramePlacement(self.model, self.data, self.fid)
        return pose_features(M.translation, M.rotation)

    def nullspace(self, q: np.ndarray) -> np.ndarray:
        """(7, 7) projector on the joint motions that leave the gripper pose unchanged at q (self-motion)."""
        J = pin.computeFrameJacobian(self.model, self.data, q, self.fid, LWA)
        self._llt.compute(J @ J.T + self.lam)
        return np.eye(7) - J.T @ self._llt.solve(J)
