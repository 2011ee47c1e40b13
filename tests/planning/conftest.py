"""Fixtures of the planning tests: one in-process Planner for the run, and scenes for it.

Loading Baxter, its collision model and the IK seed table takes seconds, so the planning
tests share one :class:`Planner` (its environment is set per request, so tests do not leak
scenes into each other).
"""

from __future__ import annotations

import numpy as np
import pytest


@pytest.fixture(scope="session")
def shared_planner():
    from app.planning.planner import Planner

    return Planner()


@pytest.fixture(scope="session")
def exact_checker(shared_planner):
    """A checker of its own for verifying plans against a grid as given (the planner pads its grids)."""
    from app.robot.collision import CollisionChecker

    return CollisionChecker(shared_planner.baxter, "right")


@pytest.fixture(scope="session")
def ball():
    """``ball(centre, radius, resolution=0.02)``: the voxel centres (on the k * resolution lattice)
    inside a ball [m], as an occupancy grid."""
    from app.body.occupancy import OccupancyGrid

    def grid(centre: np.ndarray, radius: float, resolution: float = 0.02) -> OccupancyGrid:
        lo = np.floor((np.asarray(centre) - radius) / resolution)
        hi = np.ceil((np.asarray(centre) + radius) / resolution)
        axes = [np.arange(a, b + 1) * resolution for a, b in zip(lo, hi, strict=True)]
        pts = np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, 3)
        return OccupancyGrid(pts[np.linalg.norm(pts - centre, axis=1) <= radius], resolution)

    return grid
