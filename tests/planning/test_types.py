"""PlanRequest rejects bad input naming the field; requests and results cross a process boundary."""

from __future__ import annotations

import pickle
from dataclasses import replace

import numpy as np
import pytest

from app.body.occupancy import OccupancyGrid
from app.errors import InvalidInputError, UnknownNameError
from app.geometry import Pose
from app.planning.trajectory import time_parameterize
from app.planning.types import PlanRequest, PlanResult
from app.tasks.goals import PoseGoal

Q0 = np.array([0.6, -0.55, 0.0, 1.2, 0.0, 0.9, 0.0])
GOAL = PoseGoal(
    "right", Pose(np.array([0.9, -0.2, 1.8]), np.array([0, 0.70710678, 0, 0.70710678])), np.full(7, 0.02)
)
GRID = OccupancyGrid(np.array([[1.0, 0.0, 1.0], [1.0, 0.02, 1.0]]))


def test_a_valid_request_is_frozen_and_read_only():
    req = PlanRequest("right", Q0.tolist(), GOAL, GRID, seed=3)
    assert req.q_start.shape == (7,)
    with pytest.raises(ValueError):
        req.q_start[0] = 1.0
    assert req.effective_budget_s == pytest.approx(0.55)
    assert req.wall_cap_s == pytest.approx(4 * 0.55)  # CPU-time budgets, capped at 4x in wall time


@pytest.mark.parametrize(
    "kwargs, match",
    [
        ({"q_start": np.full(7, np.nan)}, "q_start must be finite"),
        ({"q_start": np.zeros(6)}, "q_start must be 7 joint angles"),
        ({"q_start": "home"}, "q_start"),
        ({"goal": "above the head"}, "goal must be a PoseGoal"),
        ({"grid": np.zeros((3, 3))}, "grid must be an OccupancyGrid"),
        ({"grid": OccupancyGrid(np.zeros((0, 3)))}, "grid has no occupied voxels"),
        ({"grid": OccupancyGrid(np.ones((1, 3)), frame="person")}, "T_world_grid is required"),
        ({"T_world_grid": np.eye(4)}, "T_world_grid must be a Pose"),
        ({"seed": 1.5}, "seed must be an integer"),
        ({"time_budget_s": 0.0}, "time_budget_s"),
        ({"time_budget_s": float("nan")}, "time_budget_s"),
        ({"simplify_budget_s": -1.0}, "simplify_budget_s"),
        ({"speed_ratio": 2.0}, "speed_ratio"),
        ({"body_grid": np.zeros((3, 3))}, "body_grid must be a non-empty OccupancyGrid"),
        ({"body_grid": OccupancyGrid(np.zeros((0, 3)))}, "body_grid must be a non-empty OccupancyGrid"),
    ],
)
def test_bad_request_fields_are_named(kwargs, match):
    args = {"arm": "right", "q_start": Q0, "goal": GOAL, "grid": GRID, **kwargs}
    with pytest.raises(InvalidInputError, match=match):
        PlanRequest(**args)


def test_unknown_arm_lists_the_valid_arms():
    with pytest.raises(UnknownNameError, match="left, right"):
        PlanRequest("middle", Q0, GOAL)


def test_goal_for_the_other_arm_is_rejected():
    with pytest.raises(InvalidInputError, match="left arm"):
        PlanRequest("left", Q0, GOAL)


def test_nan_in_a_goal_is_rejected_where_the_goal_is_made():
    with pytest.raises(InvalidInputError, match="finite"):
        PoseGoal("right", Pose(np.array([np.nan, 0.0, 1.0])), np.full(7, 0.02))


def test_malformed_grid_is_rejected_where_the_grid_is_made():
    with pytest.raises(InvalidInputError, match=r"\(N, 3\)"):
        OccupancyGrid(np.zeros((4, 2)))


def test_request_and_result_pickle():
    req = PlanRequest("right", Q0, GOAL, GRID, T_world_grid=Pose(), seed=2, speed_ratio=0.5, body_grid=GRID)
    back = pickle.loads(pickle.dumps(req))
    np.testing.assert_array_equal(back.body_grid.points, GRID.points)
    assert replace(back, grid=None).body_grid is not None  # the worker sends the grid apart
    np.testing.assert_array_equal(back.q_start, req.q_start)
    assert back.goal.pose.as_list() == req.goal.pose.as_list() and back.speed_ratio == 0.5
    path = np.vstack([Q0, Q0 + 0.1])
    traj = time_parameterize(path, np.full(7, 1.5), np.full(7, 8.0), 0.3)
    res = PlanResult("ok", "", q_goal=path[-1], path=path, trajectory=traj, timings_ms={"total": 1.0})
    back = pickle.loads(pickle.dumps(res))
    assert back.ok and back.trajectory.duration == traj.duration


def test_failures_carry_no_path():
    res = PlanResult.failure("unreachable", "goal is 1.5 m from the shoulder", ik_status="out_of_reach")
    assert not res.ok and res.path.shape == (0, 7) and res.trajectory is None
