"""Which of Baxter's collision pairs matter when one arm moves.

The SRDF (``baxter_manipulation.srdf``) disables pairs that touch by design
(adjacent links) or never meet. Of the rest, pairs between two objects that
do not move relative to each other while one arm moves cannot change: both
fixed (torso, pedestal, head, the other arm), or both on the same joint of
the arm (the wrist, hand and fingers all ride on w2). What is left is the
arm-vs-fixed and arm-vs-arm pairs on different joints.
"""

from __future__ import annotations

import weakref

import numpy as np
import pinocchio as pin

from app.robot.model import BaxterModel

_ALLOWED: weakref.WeakKeyDictionary[BaxterModel, frozenset[tuple[str, str]]] = weakref.WeakKeyDictionary()


def allowed_pairs(baxter: BaxterModel) -> frozenset[tuple[str, str]]:
    """Name pairs (both orders) of the full robot left after the SRDF's disabled pairs are removed."""
    if baxter not in _ALLOWED:
        geom = pin.GeometryModel()
        for go in baxter.collision_model.geometryObjects:
            geom.addGeometryObject(go)
        geom.addAllCollisionPairs()
        pin.removeCollisionPairs(baxter.model, geom, str(baxter.assets.srdf))
        names = [go.name for go in geom.geometryObjects]
        pairs = {(names[cp.first], names[cp.second]) for cp in geom.collisionPairs}
        _ALLOWED[baxter] = frozenset(pairs | {(b, a) for a, b in pairs})
    return _ALLOWED[baxter]


def arm_collision_geometry(
    baxter: BaxterModel, arm: str, other_arm_q: np.ndarray
) -> tuple[pin.Model, pin.GeometryModel, list[tuple[int, int]]]:
    """The 7-DoF model of ``arm`` (base frame), its geometry with everything else fixed, the pairs.

    The other arm is locked at ``other_arm_q`` (7,) [rad], head_pan and the
    grippers' fingers at neutral. Pairs are object index pairs of the returned
    geometry model; no pair is registered in it.
    """
    other = "left" if arm == "right" else "right"
    full_q = baxter.full_configuration({other: other_arm_q})
    keep = {baxter.model.getJointId(n) for n in baxter.arm(arm).joint_names}
    lock = [j for j in range(1, baxter.model.njoints) if j not in keep]
    model, geom = pin.buildReducedModel(baxter.model, baxter.collision_model, lock, full_q)
    objs = geom.geometryObjects
    names = [go.name for go in objs]
    allowed = allowed_pairs(baxter)
    pairs = [
        (i, j)
        for i in range(len(objs))
        for j in range(i + 1, len(objs))
        if objs[i].parentJoint != objs[j].parentJoint and (names[i], names[j]) in allowed
    ]
    return model, geom, pairs
