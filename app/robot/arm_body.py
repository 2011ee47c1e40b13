"""Where Baxter's arms are, as spheres: every link's collision geometry of both arms, in world.

For whoever must keep clear of the whole arm and not only of its grippers
(the simulated person, who does not fidget into a halted arm's shoulder or
elbow). The spheres are the collision checker's own covering
(:mod:`app.robot.arm_spheres`: every point of a moving object lies in one),
placed by forward kinematics at the given joint states.
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np
import pinocchio as pin

from app.arms import ARMS, check_arm
from app.robot.collision import CollisionChecker


class ArmBody:
    """Spheres covering both arms' collision objects (the checkers' ``arm_spheres``)."""

    def __init__(self, checkers: Mapping[str, CollisionChecker]):
        self._arms = []
        for arm in ARMS:
            c = checkers[check_arm(arm)]
            s = c.arm_spheres
            T = c.baxter.T_world_base
            self._arms.append((arm, c.model, c.model.createData(), s, T.rotation, np.asarray(T.position)))

    def spheres(self, qs: Mapping[str, np.ndarray]) -> tuple[np.ndarray, np.ndarray]:
        """Centres (K, 3) [m] in world and radii (K,) [m] of the spheres, the arms at ``qs`` (7,) each."""
        centres, radii = [], []
        for arm, model, data, s, R_wb, p_wb in self._arms:
            pin.forwardKinematics(model, data, np.asarray(qs[arm], dtype=float))
            frames = [data.oMi[int(j) + 1] for j in range(int(s.joint.max()) + 1)] if len(s.joint) else []
            rot = np.array([M.rotation for M in frames])
            pos = np.array([M.translation for M in frames])
            base = np.einsum("kij,kj->ki", rot[s.joint], s.local) + pos[s.joint]
            centres.append(base @ R_wb.T + p_wb)
            radii.append(s.radii)
        return np.vstack(centres), np.concatenate(radii)
