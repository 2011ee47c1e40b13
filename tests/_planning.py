"""Test helper: one in-process Planner per test session, and scenes for it.

Loading Baxter, its collision model and the IK seed table takes seconds, so
the planning tests share one :class:`Planner` (its environment is set per
request, so tests do not leak scenes into each other).
"""

from __future__ import annotations

from functools import cache

import numpy as np

from app.body.occupancy import OccupancyGrid
from app.planning.planner import Planner
from app.robot.collision import CollisionChecker
from app.tasks.goals import PoseGoal

TOL = np.array([0.01, 0.01, 0.01, 0.02, 0.02, 0.02, 0.02])


@cache
def shared_planner() -> Planner:
    return Planner()


@cache
def exact_checker() -> CollisionChecker:
    """A checker of its own for verifying plans against a grid as given (the planner pads its grids)."""
    return CollisionChecker(shared_planner().baxter, "right")


def goal_at(q: np.ndarray, arm: str = "right") -> PoseGoal:
    """A goal the gripper reaches exactly at configuration q."""
    return PoseGoal(arm, shared_planner().baxter.arm(arm).gripper_pose(q), TOL, "test goal")


def ball(centre: np.ndarray, radius: float, resolution: float = 0.02) -> OccupancyGrid:
    """Voxel centres (on the k * resolution lattice) inside a ball [m]."""
    lo = np.floor((np.asarray(centre) - radius) / resolution)
    hi = np.ceil((np.asarray(centre) + radius) / resolution)
    axes = [np.arange(a, b + 1) * resolution for a, b in zip(lo, hi, strict=True)]
    pts = np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, 3)
    return OccupancyGrid(pts[np.linalg.norm(pts - centre, axis=1) <= radius], resolution)
