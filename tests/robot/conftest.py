"""Fixtures of the robot tests: the paper's hat goal, a small seed table, a cleared checker."""

from __future__ import annotations

import numpy as np
import pytest

HAT_QUAT = np.array([0.0, 0.70710678, 0.0, 0.70710678])  # gripper z (approach) along world +x
HAT_TOL = np.array([0.02, 0.02, 0.02, 0.05, 0.05, 0.05, 0.05])
"""Position [m] and quaternion tolerances of the hat goal."""


@pytest.fixture(scope="session")
def small_table():
    """``small_table(arm="right")``: a 4000-configuration IK seed table built in memory (the default
    100k table is built once and cached on disk; this one keeps a fresh checkout's tests fast)."""
    from functools import cache

    from app.robot.model import default_baxter
    from app.robot.seeds import build_seed_table

    @cache
    def table(arm: str = "right"):
        baxter = default_baxter()
        return build_seed_table(baxter, baxter.arm(arm), 4000, seed=7)

    return table


@pytest.fixture(scope="session")
def hat_goal():
    """``hat_goal(height, x, y=0.0, seated=False, above=0.10)``: the paper's goal, the right gripper
    pointing straight out ``above`` [m] over the head joint of a person model.

    0.10 is the brief's reading; models/tasks/hat.toml uses 0.21 (10 cm above the crown).
    """
    from app.body.person import PersonModel, Placement
    from app.geometry import Pose
    from app.skeleton import JOINT_INDEX
    from app.tasks.goals import PoseGoal

    def goal(height: float, x: float, y: float = 0.0, seated: bool = False, above: float = 0.10):
        head = PersonModel(height, seated).skeleton(Placement(x, y))[JOINT_INDEX["head"]]
        return PoseGoal("right", Pose(head + np.array([0.0, 0.0, above]), HAT_QUAT), HAT_TOL, "hat")

    return goal


@pytest.fixture(scope="session")
def empty_scene():
    """``empty_scene(checker)``: no person, no primitives, no touch links, what a shared checker
    starts each test with."""

    def clear(checker) -> None:
        checker.set_environment(None)
        checker.set_primitives()
        checker.set_touch_links(())

    return clear
