"""Test helpers of the vision tests: the real Kinect v2 recordings and wire-format frames."""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np
import pytest

from app.body.person import ArmPose, PersonModel, Placement
from app.skeleton import JOINT_NAMES

# the shared documents beside the checkout (DRESSING_SHARED_DIR for a worktree elsewhere)
SHARED = Path(os.environ.get("DRESSING_SHARED_DIR", Path(__file__).resolve().parents[2] / "shared"))
KINECT2 = SHARED / "data" / "kinect2"
RECORDINGS = ("Ges01_wavehand", "Ges02_balancinghands", "Ges03_drawlines", "Ges04_comehere",
              "Ges05_demopoint", "Ges06_chickenwing", "joints")  # fmt: skip


def recording(name: str) -> Path:
    """Path of a Kinect v2 CSV recording; skips the test if the data folder is absent."""
    path = KINECT2 / f"{name}.csv"
    if not path.is_file():
        pytest.skip(f"real recordings not available ({path})")
    return path


def wire(joints: np.ndarray, t: float, frame: str = "camera", units: str | None = "m", **extra) -> dict:
    """A DESIGN section 4 frame of (15, 3) joints."""
    obj = {
        "t": t,
        "frame": frame,
        "joints": {n: [float(v) for v in joints[i]] for i, n in enumerate(JOINT_NAMES)},
    }
    if units is not None:
        obj["units"] = units
    obj.update(extra)
    return obj


def person_joints(x: float = 2.0, y: float = 0.0, yaw: float = 0.0, height: float = 1.75, **arms: ArmPose):
    """(15, 3) world joints of a standing person model."""
    return PersonModel(height).skeleton(Placement(x, y, yaw), **arms)
