"""Test helper for the robot tests: scenes with a person, the hat goal, a small seed table.

The default IK seed table (100k configurations) is built once and cached on
disk; most robot tests use a small table built in memory instead so that they
stay fast on a fresh checkout.
"""

from __future__ import annotations

from functools import cache

import numpy as np

from app.body.capsules import skeleton_grid
from app.body.occupancy import OccupancyGrid
from app.body.person import PersonModel, Placement
from app.geometry import Pose
from app.robot.model import default_baxter
from app.robot.seeds import SeedTable, build_seed_table
from app.skeleton import JOINT_INDEX
from app.tasks.goals import PoseGoal

HAT_QUAT = np.array([0.0, 0.70710678, 0.0, 0.70710678])  # gripper z (approach) along world +x
HAT_TOL = np.array([0.02, 0.02, 0.02, 0.05, 0.05, 0.05, 0.05])
TIGHT_TOL = np.array([0.01, 0.01, 0.01, 0.02, 0.02, 0.02, 0.02])


@cache
def small_table(arm: str = "right") -> SeedTable:
    baxter = default_baxter()
    return build_seed_table(baxter, baxter.arm(arm), 4000, seed=7)


def person_grid(height: float = 1.75, x: float = 0.75, y: float = 0.0, yaw: float = 0.0) -> OccupancyGrid:
    """The capsule grid (5 cm margin) of a standing person, in world."""
    return skeleton_grid(PersonModel(height).skeleton(Placement(x, y, yaw)))


def hat_goal(height: float, x: float, y: float = 0.0, seated: bool = False, above: float = 0.10) -> PoseGoal:
    """The paper's goal: right gripper pointing straight out, ``above`` [m] over the head joint.

    0.10 is the brief's reading; models/tasks/hat.toml uses 0.21 (10 cm above the crown).
    """
    head = PersonModel(height, seated).skeleton(Placement(x, y))[JOINT_INDEX["head"]]
    return PoseGoal("right", Pose(head + np.array([0.0, 0.0, above]), HAT_QUAT), HAT_TOL, "hat")


def goal_at(q: np.ndarray, arm: str = "right", tol: np.ndarray = TIGHT_TOL) -> PoseGoal:
    """A goal the gripper reaches exactly at configuration q."""
    return PoseGoal(arm, default_baxter().arm(arm).gripper_pose(q), tol, "test goal")


def empty_scene(checker) -> None:
    """No person, no primitives, no touch links: what a shared checker starts each test with."""
    checker.set_environment(None)
    checker.set_primitives()
    checker.set_touch_links(())
