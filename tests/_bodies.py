"""Test helper: the BodyState of a person model at a placement.

Uses the vision module's body-part rule (``app.vision.body_parts``) on the
person model's skeleton, so templates and requests are tested against the
parts the tracker really reports.
"""

from __future__ import annotations

from app.body.parts import BodyPartPose, BodyState
from app.body.person import PersonModel, Placement
from app.geometry import Pose
from app.skeleton import SkeletonFrame
from app.vision.body_parts import body_state as vision_body_state


def body_state(height: float = 1.7, x: float = 0.65, y: float = 0.0, yaw: float = 0.0, seated=False, t=0.0):
    joints = PersonModel(height, seated).skeleton(Placement(x, y, yaw))
    return vision_body_state(SkeletonFrame(t, joints, "world"))


def moved(body: BodyState, dx=0.0, dy=0.0, dz=0.0, parts=None, t=None) -> BodyState:
    """``body`` with the given parts (all by default) shifted by (dx, dy, dz)."""
    parts = parts or tuple(body.parts)
    new = {}
    for name, bp in body.parts.items():
        shift = (dx, dy, dz) if name in parts else (0.0, 0.0, 0.0)
        new[name] = BodyPartPose(name, Pose(bp.position + shift, bp.quat))
    return BodyState(t=body.t if t is None else t, parts=new, user_yaw=body.user_yaw)
