"""The tracker's wire format and the real recordings, for tables of cases built at import time.

``@pytest.mark.parametrize`` lists (the recordings, the bad frames of
``tests/vision/test_frames.py``) are built when a module is imported, before any fixture
exists, so these stay plain names; the ``kinect2_recording`` fixture hands out a recording's
path and skips a test when the data folder is absent.
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np

from app.paths import PROJECT_ROOT
from app.skeleton import JOINT_NAMES

# the shared documents beside the checkout (DRESSING_SHARED_DIR for a worktree elsewhere)
SHARED = Path(os.environ.get("DRESSING_SHARED_DIR", PROJECT_ROOT.parent / "shared"))
KINECT2 = SHARED / "data" / "kinect2"
RECORDINGS = ("Ges01_wavehand", "Ges02_balancinghands", "Ges03_drawlines", "Ges04_comehere",
              "Ges05_demopoint", "Ges06_chickenwing", "joints")  # fmt: skip


def wire_frame(joints: np.ndarray, t: float, frame: str = "camera", units: str | None = "m", **extra) -> dict:
    """A DESIGN section 4 frame of (15, 3) joints, as a tracker sends it."""
    obj = {
        "t": t,
        "frame": frame,
        "joints": {n: [float(v) for v in joints[i]] for i, n in enumerate(JOINT_NAMES)},
    }
    if units is not None:
        obj["units"] = units
    obj.update(extra)
    return obj
