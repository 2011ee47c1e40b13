"""A shared simulated world for end-to-end tests: coarse feasible sets cached under a temp dir."""

from __future__ import annotations

import os
import tempfile
from functools import cache

from app.feasible.placements import FeasibleSetParams

# Coarse lattice (10 cm, 10 cm, 15 deg): enough to find placements, quick to build.
TEST_PARAMS = FeasibleSetParams(
    x_range=(0.4, 1.4), y_range=(-0.6, 0.6), yaw_range_deg=(-30, 30), n_x=11, n_y=13, n_yaw=5
)


@cache
def sim_world():
    from app.session.world import World

    os.environ.setdefault("DRESSING_CACHE_DIR", tempfile.mkdtemp(prefix="dressing-test-cache-"))
    return World(TEST_PARAMS)
