"""Forward kinematics of one Baxter arm for many configurations at once, in numpy.

Baxter's arm models (``ArmModel.model`` and the collision checker's reduced
model) are chains of seven revolute joints about their own z axes. For a
batch of configurations Q (N, 7) the placement of joint j in the base frame
is the product of the fixed joint placements and the z rotations up to j;
composing the seven steps for the whole batch in numpy costs ~0.5 us a
configuration, against ~1.6 us for one ``pin.forwardKinematics`` call from
Python. Used where hundreds of configurations are needed at a time: the dense
segment check's gripper steps (``app.planning.recheck``). The compiled kernels
(``app.robot.ik_newton``, ``app.robot.batch_proofs``) compose the same chain
one joint at a time with :func:`chain_step`; :func:`is_z_chain` says whether a
model is such a chain.
"""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin
from numba import njit

from app.errors import InvalidInputError


def is_z_chain(model: pin.Model) -> bool:
    """True for a model of revolute-z joints each on the previous one (what :class:`ChainFK` needs)."""
    return all(
        model.joints[j].shortname() == "JointModelRZ" and model.parents[j] == j - 1
        for j in range(1, model.njoints)
    )


def chain_arrays(model: pin.Model) -> tuple[np.ndarray, np.ndarray]:
    """The joints' fixed placements for the compiled kernels: rotations (n, 3, 3), translations (n, 3)."""
    joints = [model.jointPlacements[j] for j in range(1, model.njoints)]
    return np.array([M.rotation for M in joints]), np.array([M.translation for M in joints])


class ChainFK:
    """Joint placements (base frame) of a chain of z joints for a batch of configurations."""

    def __init__(self, model: pin.Model):
        if not is_z_chain(model):
            raise InvalidInputError("batch forward kinematics needs a chain of revolute-z joints")
        self.n_joints = model.njoints - 1
        self._steps = [
            (model.jointPlacements[j].rotation.copy(), model.jointPlacements[j].translation.copy())
            for j in range(1, model.njoints)
        ]

    def placements(self, Q: np.ndarray, upto: int | None = None) -> list[tuple[np.ndarray, np.ndarray]]:
        """[(R, p)] of joints 1..``upto`` (all by default) at the rows of Q (N, n_joints), base frame.

        Stacked: R (3N, 3) holds configuration i's rotation in rows 3i..3i+2, p (3N,) its
        position in entries 3i..3i+2 (``R.reshape(N, 3, 3)``, ``p.reshape(N, 3)`` unstack them).
        """
        Q = np.asarray(Q, dtype=float)
        if Q.ndim != 2 or Q.shape[1] != self.n_joints:
            raise InvalidInputError(f"configurations need shape (N, {self.n_joints}), not {Q.shape}")
        n = len(Q)
        # Rotations stacked 3 rows per configuration, positions likewise (x y z per configuration):
        # one matrix product then serves the whole batch.
        R = np.tile(np.eye(3), (n, 1))
        p = np.zeros(3 * n)
        c, s = np.repeat(np.cos(Q), 3, axis=0), np.repeat(np.sin(Q), 3, axis=0)  # (3n, joints)
        out = []
        for j, (Rj, tj) in enumerate(self._steps[:upto]):
            p = p + R @ tj
            R = R @ Rj
            x, y, cj, sj = R[:, 0].copy(), R[:, 1].copy(), c[:, j], s[:, j]
            R[:, 0] = x * cj + y * sj  # R @ Rz(q_j): the joint turns about its z axis
            R[:, 1] = y * cj - x * sj
            out.append((R, p))
        return out

    @staticmethod
    def points(placement: tuple[np.ndarray, np.ndarray], local: np.ndarray) -> np.ndarray:
        """(N, 3, K) positions (x y z on the middle axis) of K points given in a joint's frame (K, 3)."""
        R, p = placement
        out: np.ndarray = ((R @ local.T) + p[:, None]).reshape(len(p) // 3, 3, -1)
        return out


@njit(cache=True)
def chain_step(R, p, T, Rj, tj, j, q_j):  # type: ignore[no-untyped-def]  # numba types it; pragma: no cover
    """Compiled: move (R, p) from joint j-1's placement to joint j's at angle q_j, in place.

    p += R tj[j]; R = R Rj[j] Rz(q_j) (T: a 3x3 scratch). Arrays and an index, not views: a
    view in a compiled inner loop costs a reference count each time.
    """
    for r in range(3):
        p[r] += R[r, 0] * tj[j, 0] + R[r, 1] * tj[j, 1] + R[r, 2] * tj[j, 2]
    for r in range(3):
        for k in range(3):
            T[r, k] = R[r, 0] * Rj[j, 0, k] + R[r, 1] * Rj[j, 1, k] + R[r, 2] * Rj[j, 2, k]
    c, s = math.cos(q_j), math.sin(q_j)
    for r in range(3):  # R = T @ Rz(q_j): the joint turns about its own z axis
        R[r, 0] = T[r, 0] * c + T[r, 1] * s
        R[r, 1] = T[r, 1] * c - T[r, 0] * s
        R[r, 2] = T[r, 2]
