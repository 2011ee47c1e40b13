"""The canonical skeleton: the 15 OpenNI/NITE joints (DESIGN section 4).

Left and right are the person's own. A :class:`SkeletonFrame` is the value
that crosses module boundaries once a frame has been parsed and validated; the
wire format (JSON) and its validation live in ``app.vision``.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Literal, get_args

import numpy as np

from app.errors import InvalidInputError, UnknownNameError

JOINT_NAMES: tuple[str, ...] = (
    "head",
    "neck",
    "torso",
    "left_shoulder",
    "left_elbow",
    "left_hand",
    "right_shoulder",
    "right_elbow",
    "right_hand",
    "left_hip",
    "left_knee",
    "left_foot",
    "right_hip",
    "right_knee",
    "right_foot",
)
JOINT_INDEX: dict[str, int] = {n: i for i, n in enumerate(JOINT_NAMES)}
N_JOINTS = len(JOINT_NAMES)

BONES: tuple[tuple[str, str], ...] = (
    ("head", "neck"),
    ("neck", "torso"),
    ("neck", "left_shoulder"),
    ("left_shoulder", "left_elbow"),
    ("left_elbow", "left_hand"),
    ("neck", "right_shoulder"),
    ("right_shoulder", "right_elbow"),
    ("right_elbow", "right_hand"),
    ("torso", "left_hip"),
    ("left_hip", "left_knee"),
    ("left_knee", "left_foot"),
    ("torso", "right_hip"),
    ("right_hip", "right_knee"),
    ("right_knee", "right_foot"),
)
"""Connected joint pairs: bone-length checks, capsule bodies and drawing."""

FrameName = Literal["camera", "world"]
FRAME_NAMES: tuple[FrameName, ...] = get_args(FrameName)


def joint_index(name: str) -> int:
    try:
        return JOINT_INDEX[name]
    except KeyError:
        raise UnknownNameError("joint", name, JOINT_NAMES) from None


@dataclass(frozen=True)
class SkeletonFrame:
    """One validated skeleton sample."""

    t: float
    """Time [s] of the sample."""
    joints: np.ndarray
    """(15, 3) joint positions [m] in ``frame``, rows in ``JOINT_NAMES`` order."""
    frame: FrameName = "world"
    """Frame of ``joints``: ``"camera"`` (the tracker's) or ``"world"``."""
    confidence: np.ndarray = field(default_factory=lambda: np.ones(N_JOINTS))
    """(15,) tracking confidence per joint in [0, 1]."""

    def __post_init__(self) -> None:
        j = np.array(self.joints, dtype=float)
        c = np.array(self.confidence, dtype=float)
        if j.shape != (N_JOINTS, 3):
            raise InvalidInputError(f"skeleton joints must have shape (15, 3); got {j.shape}")
        if c.shape != (N_JOINTS,):
            raise InvalidInputError(f"skeleton confidence must have shape (15,); got {c.shape}")
        if self.frame not in ("camera", "world"):
            raise InvalidInputError(f"skeleton frame must be 'camera' or 'world'; got {self.frame!r}")
        j.setflags(write=False)
        c.setflags(write=False)
        object.__setattr__(self, "joints", j)
        object.__setattr__(self, "confidence", c)
        object.__setattr__(self, "t", float(self.t))

    def joint(self, name: str) -> np.ndarray:
        """(3,) position of the named joint."""
        return np.asarray(self.joints[joint_index(name)])

    def as_dict(self) -> dict[str, np.ndarray]:
        return {n: self.joints[i] for i, n in enumerate(JOINT_NAMES)}
