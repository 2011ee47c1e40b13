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

import coal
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


def fingers_name(arm: str) -> str:
    """Name of the one box that stands for the moving arm's six finger parts."""
    return f"{arm}_gripper_fingers"


def _merge_fingers(geom: pin.GeometryModel, arm: str) -> list[str]:
    """Replace the moving gripper's six finger parts by their bounding box (in the wrist frame).

    Six small objects on one rigid body cost the broadphase ~30% of a check;
    one box 2 x 5.9 x 11.8 cm covers them, and the slot between the fingers,
    with no more than a few millimetres to spare.
    """
    parts = [go for go in geom.geometryObjects if go.parentJoint != 0 and "_finger" in go.name]
    lo, hi = np.full(3, np.inf), np.full(3, -np.inf)
    for go in parts:
        M = go.placement
        obj = coal.CollisionObject(go.geometry, coal.Transform3s(M.rotation, M.translation))
        obj.computeAABB()
        lo, hi = np.minimum(lo, obj.getAABB().min_), np.maximum(hi, obj.getAABB().max_)
    joint, frame = parts[0].parentJoint, parts[0].parentFrame
    names = [go.name for go in parts]  # removing an object invalidates references into the list
    for name in names:
        geom.removeGeometryObject(name)
    centre = pin.SE3(np.eye(3), (lo + hi) / 2)
    geom.addGeometryObject(pin.GeometryObject(fingers_name(arm), joint, frame, centre, coal.Box(*(hi - lo))))
    return names


def arm_collision_geometry(
    baxter: BaxterModel, arm: str, other_arm_q: np.ndarray
) -> tuple[pin.Model, pin.GeometryModel, list[tuple[int, int]]]:
    """The 7-DoF model of ``arm`` (base frame), its geometry with everything else fixed, the pairs.

    The other arm is locked at ``other_arm_q`` (7,) [rad], head_pan and the
    grippers' fingers at neutral; the moving gripper's fingers are one box
    (:func:`fingers_name`), allowed to collide with whatever any finger part may.
    Pairs are object index pairs of the returned geometry model; no pair is
    registered in it.
    """
    other = "left" if arm == "right" else "right"
    full_q = baxter.full_configuration({other: other_arm_q})
    keep = {baxter.model.getJointId(n) for n in baxter.arm(arm).joint_names}
    lock = [j for j in range(1, baxter.model.njoints) if j not in keep]
    model, geom = pin.buildReducedModel(baxter.model, baxter.collision_model, lock, full_q)
    finger_parts = _merge_fingers(geom, arm)
    objs = geom.geometryObjects
    names = [go.name for go in objs]
    allowed = allowed_pairs(baxter)

    def may_collide(a: str, b: str) -> bool:
        a_parts = finger_parts if a == fingers_name(arm) else [a]
        b_parts = finger_parts if b == fingers_name(arm) else [b]
        return any((x, y) in allowed for x in a_parts for y in b_parts)

    pairs = [
        (i, j)
        for i in range(len(objs))
        for j in range(i + 1, len(objs))
        if objs[i].parentJoint != objs[j].parentJoint and may_collide(names[i], names[j])
    ]
    return model, geom, pairs
