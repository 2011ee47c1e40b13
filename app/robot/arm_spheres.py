"""Spheres covering the moving arm's collision objects, placed for batches of configurations.

The batch proofs of the collision checker (:mod:`app.robot.collision`) reason
about spheres, not about coal's shapes: every moving object is covered by a
few spheres (every point of the object lies in one of them), so a proof that
all spheres are clear of something is a proof that the object is.

- a cylinder of radius r and half-length h is cut into k = ceil(2h / r) slabs
  (half-length at most r / 2), one sphere of radius sqrt(r^2 + (h/k)^2) about
  each slab's centre;
- a box is cut alike along its longest side, into slabs about as long as the
  box is wide;
- a sphere is itself; any other shape is covered as its local bounding box.

The spheres are placed and tested for batches of configurations by the
compiled kernel of :mod:`app.robot.batch_proofs`.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import coal
import numpy as np
import pinocchio as pin

from app.errors import ModelError


def covering_spheres(geometry: coal.CollisionGeometry, placement: pin.SE3) -> tuple[np.ndarray, np.ndarray]:
    """Centres (K, 3) in the parent joint's frame and radii (K,) of spheres covering ``geometry``."""
    if isinstance(geometry, coal.Sphere):
        return placement.translation[None].copy(), np.array([geometry.radius])
    if isinstance(geometry, coal.Cylinder):
        r, h = float(geometry.radius), float(geometry.halfLength)
        centre, half, axis, radial = np.zeros(3), np.array([r, r, h]), 2, r
        k = max(1, math.ceil(2.0 * h / r))  # slabs of half-length <= r / 2
    else:
        if isinstance(geometry, coal.Box):
            centre, half = np.zeros(3), np.asarray(geometry.halfSide, dtype=float)
        else:
            geometry.computeLocalAABB()
            box = geometry.aabb_local
            centre, half = 0.5 * (box.min_ + box.max_), 0.5 * (box.max_ - box.min_)
        small, middle, axis = np.argsort(half)
        radial = float(np.hypot(half[small], half[middle]))
        k = max(1, math.ceil(half[axis] / max(half[middle], 1e-6)))  # slabs about as long as wide
    h_slab = half[axis] / k
    offsets = (-half[axis] + h_slab * (2 * np.arange(k) + 1))[:, None] * np.eye(3)[axis]
    local = centre + offsets
    centres = (placement.rotation @ local.T).T + placement.translation
    return centres, np.full(k, math.hypot(radial, h_slab))


class ArmSpheres:
    """Spheres covering chosen collision objects of an arm, in the frames of the joints carrying them."""

    def __init__(self, objects: Sequence[pin.GeometryObject]):
        joint, local, radii, owner = [], [], [], []
        for k, go in enumerate(objects):
            if go.parentJoint == 0:
                raise ModelError(f"{go.name} is fixed, not a part of the arm")
            centres, r = covering_spheres(go.geometry, go.placement)
            joint += [int(go.parentJoint) - 1] * len(r)
            local.append(centres)
            radii.append(r)
            owner += [k] * len(r)
        self.joint = np.array(joint, dtype=np.int64)
        """(K,) index (0 = the first joint) of the joint carrying each sphere."""
        self.local = np.vstack(local) if local else np.zeros((0, 3))
        """(K, 3) [m] sphere centres in their joint's frame."""
        self.radii = np.concatenate(radii) if radii else np.zeros(0)
        """(K,) [m] sphere radii."""
        self.owner = np.array(owner, dtype=np.int64)
        """(K,) index in ``objects`` of the object each sphere covers."""


def world_box(go: pin.GeometryObject) -> tuple[np.ndarray, np.ndarray]:
    """(lo, hi) (3,) of the axis-aligned box around a fixed object at its placement (coal's AABB)."""
    M = go.placement
    obj = coal.CollisionObject(go.geometry, coal.Transform3s(M.rotation, M.translation))
    obj.computeAABB()
    box = obj.getAABB()
    return np.array(box.min_), np.array(box.max_)
