"""``python -m app bench planning --set hard``: problems whose straight joint segment hits the person."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from app.bench.planning import VERIFY
from app.bench.planning_hard import hard_suite, hits_person
from app.planning.planner import Planner
from app.planning.recheck import check_segment, gripper_position_fn
from app.robot.collision import CollisionChecker

ROOT = Path(__file__).resolve().parents[2]
STANDARD_KEYS = {  # the keys of today's `bench planning --json`
    "problems", "problems_detail", "ik", "plan", "plan_collision_checks", "simplify", "end_to_end",
    "end_to_end_breakdown", "end_to_end_cpu", "end_to_end_direct", "end_to_end_rrt_connect",
    "end_to_end_new_grid", "environment_build", "infeasible", "plan_methods", "collision_checks_per_s",
    "dense_recheck_failures", "returned_path_collisions", "goal_misses", "trajectory_limit_violations",
    "motion_duration", "peak_rss_mb", "padding_voxels", "seed", "quick", "wall_s",
}  # fmt: skip


@pytest.fixture(scope="module")
def report():
    cmd = [
        sys.executable,
        "-m",
        "app",
        "bench",
        "planning",
        "--set",
        "hard",
        "--quick",
        "--json",
        "--seed",
        "3",
    ]
    out = subprocess.run(cmd, capture_output=True, text=True, cwd=ROOT, timeout=300)
    assert out.returncode == 0, out.stderr
    assert out.stderr == ""
    return json.loads(out.stdout)


@pytest.fixture(scope="module")
def planner():
    p = Planner()
    p.warm_up()
    return p


@pytest.mark.slow
def test_hard_quick_benchmark_reports_todays_keys_and_the_success_rate(report):
    assert set(report) >= STANDARD_KEYS | {"success_rate", "set"}
    assert report["set"] == "hard" and report["quick"] is True and report["seed"] == 3
    assert report["problems_detail"]["reachable"] >= 3  # problems with a known solution, all planned
    assert report["end_to_end"]["n"] == report["problems_detail"]["reachable"]
    assert report["success_rate"] is not None and 0.0 <= report["success_rate"] <= 1.0
    assert report["dense_recheck_failures"] == 0
    assert report["returned_path_collisions"] == 0 and report["goal_misses"] == 0
    assert report["trajectory_limit_violations"] == 0


@pytest.mark.slow
def test_every_hard_problem_has_a_straight_segment_into_the_person(planner):
    problems, _ = hard_suite(planner, quick=True)
    assert len(problems) >= 3
    assert {p.arm for p in problems} == {"left", "right"}  # the backpack's right strap is the left arm's
    assert any(p.seated for p in problems) and any(not p.seated for p in problems)
    for p in problems:
        exact = CollisionChecker(planner.baxter, p.arm)
        exact.set_environment(p.grid)  # the person as given, not the planner's padded copy
        arm = planner.baxter.arm(p.arm)
        assert p.q_start is not None and p.q_goal is not None
        assert exact.is_valid(p.q_start) and exact.is_valid(p.q_goal), p.name
        assert p.goal.is_satisfied_by(arm.gripper_pose(p.q_goal)), p.name
        fk = gripper_position_fn(arm)
        free, _, _ = check_segment(p.q_start, p.q_goal, exact.is_valid, fk, VERIFY)
        assert not free, f"{p.name}: the straight segment is free"
        assert hits_person(exact, p.q_start, p.q_goal, fk, VERIFY), f"{p.name}: it hits only the robot"


@pytest.mark.slow
def test_hard_problems_start_where_the_previous_goal_left_the_arm(planner):
    problems, _ = hard_suite(planner, quick=True)
    homes = {a: planner.baxter.arm(a).home for a in ("left", "right")}
    firsts = [p for p in problems if p.label.endswith("#0")]
    for p in firsts:
        assert np.allclose(p.q_start, homes[p.arm])
    later = [p for p in problems if not p.label.endswith("#0")]
    assert later, "a multi-goal task's later goals start away from home"
