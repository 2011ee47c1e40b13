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
in their own loops; :func:`is_z_chain` says whether a model is such a chain.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from app.errors import InvalidInputError


def is_z_chain(model: pin.Model) -> bool:
    """True for a model of revolute-z joints each on the previous one (what :class:`ChainFK` needs)."""
    return all(
        model.joints[j].shortname() == "JointModelRZ" and model.parents[j] == j - 1
        for j in range(1, model.njoints)
    )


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
        return ((R @ local.T) + p[:, None]).reshape(len(p) // 3, 3, -1)
