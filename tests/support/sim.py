"""A shared simulated world for end-to-end tests: coarse feasible sets in the run's one cache dir.

tests/conftest.py sets ``DRESSING_CACHE_DIR`` (if unset) before any test, so the tests' own
subprocesses find the sets this world built.
"""

from __future__ import annotations

from functools import cache

from app.experiments.cli import COARSE

# Coarse lattice (10 cm, 10 cm, 15 deg): enough to find placements, quick to build. The lattice of
# ``--coarse``, so that the tests' ``run``/``simulate --coarse`` subprocesses find the sets built here.
TEST_PARAMS = COARSE


@cache
def sim_world():
    from app.session.world import World

    return World(TEST_PARAMS)
