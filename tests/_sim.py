"""A shared simulated world for end-to-end tests: coarse feasible sets in the run's one cache dir.

tests/conftest.py sets ``DRESSING_CACHE_DIR`` (if unset) before any test, so the tests' own
subprocesses find the sets this world built.
"""

from __future__ import annotations

from functools import cache

from app.feasible.placements import FeasibleSetParams

# Coarse lattice (10 cm, 10 cm, 15 deg): enough to find placements, quick to build.
TEST_PARAMS = FeasibleSetParams(
    x_range=(0.4, 1.4), y_range=(-0.6, 0.6), yaw_range_deg=(-30, 30), n_x=11, n_y=13, n_yaw=5
)


@cache
def sim_world():
    from app.session.world import World

    return World(TEST_PARAMS)
