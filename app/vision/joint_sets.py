"""Other trackers' joint sets mapped onto the 15 OpenNI joints (DESIGN section 3).

Each OpenNI joint is one joint of the other set, or the mean of two:

- **Kinect v2** (25 joints, SDK ``JointType`` order): OpenNI's ``neck`` sits
  just above the shoulder line, which is Kinect v2's ``SpineShoulder`` (its
  ``Neck`` is higher, mid-neck); ``torso`` is ``SpineMid``; ``hand`` is
  ``HandLeft/Right`` (the palm); ``foot`` is the ankle, as in
  ``app.body.person`` (``AnkleLeft/Right``; Kinect v2's ``Foot`` joints are
  on the toes and mostly inferred). Camera space is the same as Kinect v1's:
  metres, x to the sensor's left, y up, z away from the sensor. Tracking
  state 0 / 1 / 2 (not tracked / inferred / tracked) -> confidence 0 / 0.5 / 1.
- **Azure Kinect** (32 joints, Body Tracking SDK ``k4abt_joint_id_t`` order):
  ``neck`` is ``NECK``, ``torso`` the mean of ``SPINE_NAVEL`` and
  ``SPINE_CHEST``, ``hand`` ``HAND_*``, ``foot`` ``ANKLE_*``. Its camera
  space is millimetres with x right, y down, z forward; :func:`from_azure_kinect`
  returns Kinect camera space (x left, y up: a half turn about z) in metres,
  so one ``T_world_camera`` serves both. Confidence levels 0-3 (none, low,
  medium, high) -> 0, 0.33, 0.67, 1.

Left and right are the person's own in all three sets.
"""

from __future__ import annotations

import numpy as np

from app.errors import InvalidInputError, UnknownNameError
from app.skeleton import JOINT_NAMES, N_JOINTS

KINECT2_JOINTS: tuple[str, ...] = (
    "SpineBase", "SpineMid", "Neck", "Head", "ShoulderLeft", "ElbowLeft", "WristLeft", "HandLeft",
    "ShoulderRight", "ElbowRight", "WristRight", "HandRight", "HipLeft", "KneeLeft", "AnkleLeft",
    "FootLeft", "HipRight", "KneeRight", "AnkleRight", "FootRight", "SpineShoulder", "HandTipLeft",
    "ThumbLeft", "HandTipRight", "ThumbRight",
)  # fmt: skip
AZURE_KINECT_JOINTS: tuple[str, ...] = (
    "PELVIS", "SPINE_NAVEL", "SPINE_CHEST", "NECK", "CLAVICLE_LEFT", "SHOULDER_LEFT", "ELBOW_LEFT",
    "WRIST_LEFT", "HAND_LEFT", "HANDTIP_LEFT", "THUMB_LEFT", "CLAVICLE_RIGHT", "SHOULDER_RIGHT",
    "ELBOW_RIGHT", "WRIST_RIGHT", "HAND_RIGHT", "HANDTIP_RIGHT", "THUMB_RIGHT", "HIP_LEFT", "KNEE_LEFT",
    "ANKLE_LEFT", "FOOT_LEFT", "HIP_RIGHT", "KNEE_RIGHT", "ANKLE_RIGHT", "FOOT_RIGHT", "HEAD", "NOSE",
    "EYE_LEFT", "EAR_LEFT", "EYE_RIGHT", "EAR_RIGHT",
)  # fmt: skip

KINECT2_TO_OPENNI: dict[str, tuple[str, ...]] = {
    "head": ("Head",),
    "neck": ("SpineShoulder",),
    "torso": ("SpineMid",),
    "left_shoulder": ("ShoulderLeft",),
    "left_elbow": ("ElbowLeft",),
    "left_hand": ("HandLeft",),
    "right_shoulder": ("ShoulderRight",),
    "right_elbow": ("ElbowRight",),
    "right_hand": ("HandRight",),
    "left_hip": ("HipLeft",),
    "left_knee": ("KneeLeft",),
    "left_foot": ("AnkleLeft",),
    "right_hip": ("HipRight",),
    "right_knee": ("KneeRight",),
    "right_foot": ("AnkleRight",),
}
AZURE_KINECT_TO_OPENNI: dict[str, tuple[str, ...]] = {
    "head": ("HEAD",),
    "neck": ("NECK",),
    "torso": ("SPINE_NAVEL", "SPINE_CHEST"),
    "left_shoulder": ("SHOULDER_LEFT",),
    "left_elbow": ("ELBOW_LEFT",),
    "left_hand": ("HAND_LEFT",),
    "right_shoulder": ("SHOULDER_RIGHT",),
    "right_elbow": ("ELBOW_RIGHT",),
    "right_hand": ("HAND_RIGHT",),
    "left_hip": ("HIP_LEFT",),
    "left_knee": ("KNEE_LEFT",),
    "left_foot": ("ANKLE_LEFT",),
    "right_hip": ("HIP_RIGHT",),
    "right_knee": ("KNEE_RIGHT",),
    "right_foot": ("ANKLE_RIGHT",),
}
JOINT_SETS: dict[str, tuple[tuple[str, ...], dict[str, tuple[str, ...]]]] = {
    "kinect2": (KINECT2_JOINTS, KINECT2_TO_OPENNI),
    "azure_kinect": (AZURE_KINECT_JOINTS, AZURE_KINECT_TO_OPENNI),
}
AZURE_TO_KINECT_AXES = np.diag([-1.0, -1.0, 1.0])  # x right, y down -> x left, y up


def _mapping_matrix(names: tuple[str, ...], mapping: dict[str, tuple[str, ...]]) -> np.ndarray:
    """(15, n) averaging matrix: OpenNI joint i = mean of its source joints."""
    index = {n: i for i, n in enumerate(names)}
    W = np.zeros((N_JOINTS, len(names)))
    for i, name in enumerate(JOINT_NAMES):
        src = mapping[name]
        for s in src:
            W[i, index[s]] = 1.0 / len(src)
    return W


_W = {k: _mapping_matrix(*v) for k, v in JOINT_SETS.items()}


def map_joint_set(
    joint_set: str, positions: np.ndarray, confidence: np.ndarray | None = None
) -> tuple[np.ndarray, np.ndarray]:
    """(n, 3) positions and (n,) confidences of ``joint_set`` -> (15, 3), (15,) OpenNI.

    Positions keep their units and axes; a mean joint's confidence is the
    lowest of its sources'.
    """
    if joint_set not in _W:
        raise UnknownNameError("joint set", joint_set, tuple(_W))
    W = _W[joint_set]
    p = np.asarray(positions, dtype=float)
    if p.shape != (W.shape[1], 3):
        raise InvalidInputError(f"{joint_set} positions must have shape ({W.shape[1]}, 3); got {p.shape}")
    c = np.ones(W.shape[1]) if confidence is None else np.asarray(confidence, dtype=float)
    if c.shape != (W.shape[1],):
        raise InvalidInputError(f"{joint_set} confidences must have shape ({W.shape[1]},); got {c.shape}")
    conf = np.where(W > 0, c[None, :], np.inf).min(axis=1)
    return W @ p, conf


def from_kinect2(positions: np.ndarray, states: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Kinect v2 (25, 3) camera-space metres + tracking states 0/1/2 -> OpenNI (15, 3), (15,)."""
    conf = None if states is None else np.asarray(states, dtype=float) / 2.0
    return map_joint_set("kinect2", positions, conf)


def from_azure_kinect(
    positions_mm: np.ndarray, levels: np.ndarray | None = None
) -> tuple[np.ndarray, np.ndarray]:
    """Azure Kinect (32, 3) [mm], x right y down + levels 0-3 -> OpenNI in Kinect camera space [m]."""
    conf = None if levels is None else np.asarray(levels, dtype=float) / 3.0
    j, c = map_joint_set("azure_kinect", positions_mm, conf)
    return (j @ AZURE_TO_KINECT_AXES.T) / 1000.0, c
