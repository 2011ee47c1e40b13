"""Test helper: a BodyState for a person model at a placement (upright parts).

Stands in for the vision module's body-part rule in tests of templates,
constraints and interactions: head and torso at their joints, each arm at its
elbow (about half-way from shoulder to hand); every part frame is the user's
yaw about +z.
"""

from __future__ import annotations

from app.body.parts import BodyPartPose, BodyState
from app.body.person import PersonModel, Placement
from app.geometry import Pose, quat_from_yaw
from app.skeleton import JOINT_INDEX

PART_JOINT = {"head": "head", "torso": "torso", "left_arm": "left_elbow", "right_arm": "right_elbow"}


def body_state(height: float = 1.7, x: float = 0.65, y: float = 0.0, yaw: float = 0.0, seated=False, t=0.0):
    joints = PersonModel(height, seated).skeleton(Placement(x, y, yaw))
    q = quat_from_yaw(yaw)
    parts = {p: BodyPartPose(p, Pose(joints[JOINT_INDEX[j]], q)) for p, j in PART_JOINT.items()}
    return BodyState(t=t, parts=parts, user_yaw=yaw)


def moved(body: BodyState, dx=0.0, dy=0.0, dz=0.0, parts=None, t=None) -> BodyState:
    """``body`` with the given parts (all by default) shifted by (dx, dy, dz)."""
    parts = parts or tuple(body.parts)
    new = {}
    for name, bp in body.parts.items():
        shift = (dx, dy, dz) if name in parts else (0.0, 0.0, 0.0)
        new[name] = BodyPartPose(name, Pose(bp.position + shift, bp.quat))
    return BodyState(t=body.t if t is None else t, parts=new, user_yaw=body.user_yaw)
