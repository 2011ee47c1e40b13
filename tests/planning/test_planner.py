"""The in-process planner: around obstacles, within limits, halted and re-planned, quiet, reproducible."""

from __future__ import annotations

import pickle
import subprocess
import sys
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from app.errors import InvalidInputError
from app.geometry import Pose
from app.planning.recheck import RecheckSettings, dense_recheck, gripper_position_fn
from app.planning.types import PlanRequest, PlanResult
from app.tasks.goals import PoseGoal

ARM = "right"
Q_FAR = np.array([0.5, -1.1, 0.0, 1.0, 0.0, 1.0, 0.0])  # gripper 0.5 m from home's
FINE = RecheckSettings(max_step_rad=0.005, max_gripper_step_m=0.005)


@pytest.fixture(scope="module")
def planner(shared_planner):
    return shared_planner


@pytest.fixture(scope="module")
def home(planner):
    return planner.baxter.arm(ARM).home


@pytest.fixture(scope="module")
def blocked(planner, home, ball, goal_at):
    """A ball of voxels around the gripper half-way along the straight joint-space line to Q_FAR's pose."""
    planner.set_environment(ARM, None, None)
    q_ik = planner.ik_solver(ARM).solve(goal_at(Q_FAR), seed=0, q_hint=home).q
    mid = planner.baxter.arm(ARM).gripper_pose(0.5 * (home + q_ik)).position
    return ball(mid, 0.06)


def _assert_valid_and_within_limits(planner, res: PlanResult, grid, start, checker):
    assert res.ok, res.reason
    arm = planner.baxter.arm(ARM)
    checker.set_environment(grid)
    np.testing.assert_allclose(res.path[0], start)
    assert dense_recheck(res.path, checker.is_valid, gripper_position_fn(arm), FINE).ok
    traj = res.trajectory
    dt = 1e-3
    q, qd = traj.sample_many(np.arange(0.0, traj.duration + dt, dt))
    ratio = planner.baxter.config.speed_ratio
    assert np.all(np.abs(qd) <= arm.velocity_limits * ratio * (1 + 1e-9))
    assert np.all(np.abs(np.diff(qd, axis=0)) / dt <= arm.acceleration_limits * ratio * (1 + 1e-6))
    assert all(checker.is_valid(x) for x in q[::20])  # the timed motion, not just the waypoints


def test_free_straight_line_is_used_directly(planner, home, exact_checker, goal_at):
    goal = goal_at(home + np.array([0.2, -0.2, 0.0, 0.1, 0.0, 0.1, 0.0]))
    res = planner.plan(PlanRequest(ARM, home, goal, seed=1))
    assert res.ok and res.plan_method == "direct" and len(res.path) == 2
    assert res.ik_status == "ok" and res.timings_ms["simplify"] == 0.0
    assert goal.is_satisfied_by(planner.baxter.arm(ARM).gripper_pose(res.trajectory.end_q))
    _assert_valid_and_within_limits(planner, res, None, home, exact_checker)


@pytest.fixture
def one_ik_solution(planner):
    """The shared planner with no alternative IK solutions tried (direct, else RRT-Connect)."""
    settings = planner.settings
    planner.settings = replace(settings, direct_alternatives=0)
    yield planner
    planner.settings = settings


def test_plan_goes_around_an_obstacle_on_the_straight_line(
    one_ik_solution, home, blocked, exact_checker, goal_at
):
    planner = one_ik_solution
    goal = goal_at(Q_FAR)
    res = planner.plan(PlanRequest(ARM, home, goal, blocked, seed=2))
    assert res.plan_method == "rrt_connect"
    assert len(res.path) >= 3  # it had to leave the straight line
    assert goal.is_satisfied_by(planner.baxter.arm(ARM).gripper_pose(res.path[-1]))
    assert set(res.timings_ms) >= {"ik", "plan", "simplify", "recheck", "timing", "total"}
    assert res.recheck_failures == 0
    _assert_valid_and_within_limits(planner, res, blocked, home, exact_checker)


def test_another_ik_solution_with_a_free_straight_line_is_used(
    planner, home, blocked, exact_checker, goal_at
):
    """The obstacle blocks the line to the first IK solution; another arm posture's line is free."""
    goal = goal_at(Q_FAR)
    first = planner.ik_solver(ARM).solve(goal, seed=2, q_hint=home)
    planner.set_environment(ARM, blocked, None)
    assert not planner._segments(ARM).segment_free(home, first.q)
    res = planner.plan(PlanRequest(ARM, home, goal, blocked, seed=2))
    assert res.plan_method == "direct" and len(res.path) == 2
    assert not np.allclose(res.q_goal, first.q) and np.array_equal(res.path[-1], res.q_goal)
    assert goal.is_satisfied_by(planner.baxter.arm(ARM).gripper_pose(res.q_goal))
    _assert_valid_and_within_limits(planner, res, blocked, home, exact_checker)


def test_same_seed_same_path(planner, home, blocked, goal_at):
    req = PlanRequest(ARM, home, goal_at(Q_FAR), blocked, seed=7, time_budget_s=5.0)
    a, b = planner.plan(req, try_direct=False), planner.plan(req, try_direct=False)
    assert a.ok and b.ok
    np.testing.assert_allclose(a.path, b.path)


def test_halt_then_replan_from_where_the_arm_stopped(planner, home, blocked, exact_checker, goal_at):
    res = planner.plan(PlanRequest(ARM, home, goal_at(Q_FAR), blocked, seed=3))
    assert res.ok
    halted = res.trajectory.halt(0.4 * res.trajectory.duration)
    q_stop = halted.end_q
    assert planner.checker(ARM).is_valid(q_stop)  # on the checked path
    again = planner.plan(PlanRequest(ARM, q_stop, goal_at(Q_FAR), blocked, seed=4))
    _assert_valid_and_within_limits(planner, again, blocked, q_stop, exact_checker)


def test_unreachable_goal_is_answered_by_ik_without_planning(planner, home):
    far = PoseGoal(ARM, Pose(np.array([2.5, -0.3, 1.5])), np.full(7, 0.02), "too far")
    res = planner.plan(PlanRequest(ARM, home, far, seed=1))
    assert res.status == "unreachable" and res.ik_status == "out_of_reach"
    assert "too far" in res.reason and res.trajectory is None
    assert res.timings_ms["plan"] == 0.0 and res.plan_method == "none"


def test_goal_inside_the_person_is_unreachable_in_collision(planner, home, ball, goal_at):
    q = Q_FAR
    grid = ball(planner.baxter.arm(ARM).gripper_pose(q).position, 0.08)
    res = planner.plan(PlanRequest(ARM, home, goal_at(q), grid, seed=1))
    assert res.status == "unreachable" and res.ik_status == "in_collision"


def test_start_in_collision_is_reported(planner, home, ball, goal_at):
    grid = ball(planner.baxter.arm(ARM).gripper_pose(home).position, 0.08)
    res = planner.plan(PlanRequest(ARM, home, goal_at(Q_FAR), grid, seed=1))
    assert res.status == "no_path" and "start configuration is in collision" in res.reason


def test_start_outside_joint_limits_names_the_joint(planner, home, goal_at):
    q = home.copy()
    q[3] = 3.5  # e1 upper limit is 2.618
    with pytest.raises(InvalidInputError, match="right_e1 = 3.500"):
        planner.plan(PlanRequest(ARM, q, goal_at(Q_FAR), seed=1))


def test_other_arm_configuration_is_used_and_checked(planner, home, goal_at):
    goal = goal_at(home + np.array([0.2, -0.2, 0.0, 0.1, 0.0, 0.1, 0.0]))
    left_home = planner.baxter.arm("left").home
    res = planner.plan(PlanRequest(ARM, home, goal, seed=1, other_arm_q=left_home + 0.05))
    assert res.ok
    np.testing.assert_allclose(planner.checker(ARM).other_arm_q, left_home + 0.05)
    bad = left_home.copy()
    bad[1] = -3.0  # left_s1 lower limit is -2.147
    with pytest.raises(
        InvalidInputError, match="other_arm_q is outside the left arm's joint limits: left_s1"
    ):
        planner.plan(PlanRequest(ARM, home, goal, seed=1, other_arm_q=bad))
    planner.plan(PlanRequest(ARM, home, goal, seed=1, other_arm_q=left_home))  # put it back


def test_same_grid_is_not_rebuilt(planner, home, blocked, goal_at):
    planner.plan(PlanRequest(ARM, home, goal_at(Q_FAR), blocked, seed=5))
    builds = planner.environment_builds
    planner.plan(PlanRequest(ARM, home, goal_at(Q_FAR), blocked, seed=6))
    assert planner.environment_builds == builds


def test_planning_prints_nothing(planner, home, blocked, capfd, goal_at):
    capfd.readouterr()
    planner.plan(PlanRequest(ARM, home, goal_at(Q_FAR), blocked, seed=8), try_direct=False)
    planner.plan(PlanRequest(ARM, home, goal_at(Q_FAR), blocked, seed=9), try_direct=False)
    out, err = capfd.readouterr()
    assert out == "" and err == ""


SCRIPT = """
import numpy as np
from app.planning.ompl_rrt import rrt_connect
lo, hi = -np.ones(7), np.ones(7)
for seed in (1, 2):
    r = rrt_connect(lo, hi, lambda q: abs(q[0]) > 0.2 or q[1] > 0.5, np.r_[-0.8, np.zeros(6)],
                    np.r_[0.8, np.zeros(6)], 1.0, seed)
    assert r.solved
print("done")
"""


@pytest.mark.slow
def test_no_ompl_or_nanobind_output_reaches_the_terminal_even_at_exit():
    root = Path(__file__).resolve().parents[2]
    out = subprocess.run(
        [sys.executable, "-c", SCRIPT], capture_output=True, text=True, cwd=root, timeout=120
    )
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip() == "done"
    assert out.stderr == ""  # no OMPL log lines, no "nanobind: leaked ..." at exit


def test_compiled_kernels_keep_one_signature_whatever_the_goal_arrays_flags(planner, home, goal_at):
    """A second signature means numba compiling for seconds inside a request (a worker's timeout)."""
    from app.robot.batch_proofs import scene_indices
    from app.robot.ik_newton import _newton

    goal = goal_at(Q_FAR)
    unpickled = pickle.loads(pickle.dumps(goal))  # as a request reaches the worker
    assert not goal.pose.quat.flags.writeable and unpickled.pose.quat.flags.writeable
    for g in (goal, unpickled):
        assert planner.plan(PlanRequest(ARM, home, g, None, seed=1)).ok
    Q = np.linspace(home, Q_FAR, 40)
    Q.setflags(write=False)
    assert planner.checker(ARM).first_invalid(Q) == -1
    assert len(_newton.signatures) == 1 and len(scene_indices.signatures) == 1


def test_a_start_in_the_padding_shell_only_is_planned_on_the_unpadded_grid():
    """An arm holding a sleeve next to an arm that swayed a centimetre still moves on, safely."""
    from app.body.capsules import skeleton_grid
    from app.body.person import PersonModel, Placement
    from app.planning.planner import Planner
    from app.planning.types import PlanRequest
    from app.robot.model import default_baxter

    baxter = default_baxter()
    planner = Planner(baxter)
    arm = baxter.arm("right")
    q = arm.home
    gripper = arm.gripper_pose(q).position
    checker = planner.checker("right")
    found = None
    for x in np.arange(0.45, 0.9, 0.005):  # walk a person towards the resting arm until it touches
        grid = skeleton_grid(PersonModel(1.7).skeleton(Placement(float(x), float(gripper[1]) - 0.3, 0.0)))
        planner.set_environment("right", grid, None)
        padded_ok = checker.is_valid(q)
        checker.set_environment(grid, None)
        bare_ok = checker.is_valid(q)
        planner._env["right"].grid = None
        if bare_ok and not padded_ok:
            found = grid
            break
    if found is None:
        pytest.skip("no placement put the resting arm in the padding shell only")
    goal = PoseGoal("right", arm.gripper_pose(q), np.full(7, 0.05), "stay")
    res = planner.plan(PlanRequest("right", q, goal, found, seed=1, time_budget_s=0.5))
    assert res.ok and "unpadded" in res.reason
    inside = skeleton_grid(PersonModel(1.7).skeleton(Placement(float(gripper[0]), float(gripper[1]), 0.0)))
    res = planner.plan(PlanRequest("right", q, goal, inside, seed=1, time_budget_s=0.5))
    assert res.status == "no_path" and "start configuration is in collision" in res.reason


def _person_into_the_gripper(planner, q):
    """A standing person walked towards the resting arm until the gripper alone is inside their
    padded model and clear of their true body (came closer to a gripper that holds at them)."""
    from app.body.capsules import skeleton_grid
    from app.body.person import PersonModel, Placement

    arm = planner.baxter.arm(ARM)
    gripper = arm.gripper_pose(q).position
    checker = planner.checker(ARM)
    for x in np.arange(0.45, 0.9, 0.005):
        joints = PersonModel(1.7).skeleton(Placement(float(x), float(gripper[1]) - 0.3, 0.0))
        grid, body = skeleton_grid(joints), skeleton_grid(joints, margin=0.0)
        checker.set_environment(grid, None)
        pairs = checker.collisions(q)
        checker.set_environment(body, None)
        clear = checker.is_valid(q)
        planner._env[ARM].grid = None  # the planner sets its padded grid again
        if pairs and all(b == "person" and "gripper" in a for a, b in pairs) and clear:
            return grid, body
    pytest.skip("no placement put the resting gripper alone inside the person's margin")


def test_a_gripper_the_person_came_close_to_backs_out_then_plans_on(planner, exact_checker):
    """The sleeve at the elbow, the person one step closer: the arm backs out of their margin
    (clear of their true body all the way) and reaches the next goal, instead of no_path forever."""
    arm = planner.baxter.arm(ARM)
    q = arm.home
    grid, body = _person_into_the_gripper(planner, q)
    goal = PoseGoal(ARM, arm.gripper_pose(Q_FAR), np.full(7, 0.05), "next")
    refused = planner.plan(PlanRequest(ARM, q, goal, grid, seed=1))
    assert refused.status == "no_path" and "start configuration is in collision" in refused.reason
    res = planner.plan(PlanRequest(ARM, q, goal, grid, seed=1, body_grid=body))
    assert res.ok, res.reason
    assert "backed the gripper" in res.reason and "out of the person's padded model" in res.reason
    np.testing.assert_allclose(res.path[0], q)
    exact_checker.set_environment(body)
    assert dense_recheck(res.path, exact_checker.is_valid, gripper_position_fn(arm), FINE).ok
    exact_checker.set_environment(grid)
    leaves = [i for i, x in enumerate(res.path) if exact_checker.is_valid(x)]
    assert leaves and all(exact_checker.is_valid(x) for x in res.path[leaves[0] :])  # out, then clear
    t = np.linspace(0.0, res.trajectory.duration, 200)
    assert all(
        exact_checker.is_valid(x) for x in res.trajectory.sample_many(t)[0][t > res.trajectory.duration / 2]
    )


def test_a_start_touching_the_wheelchair_or_the_robot_is_still_refused(planner, ball):
    """Only the gripper, only within the person's margin, is backed out."""
    from app.body.occupancy import OccupancyGrid

    arm = planner.baxter.arm(ARM)
    q = arm.home
    grid, body = _person_into_the_gripper(planner, q)
    goal = PoseGoal(ARM, arm.gripper_pose(Q_FAR), np.full(7, 0.05), "next")
    far = OccupancyGrid(body.points + np.array([1.0, 0.0, 0.0]), body.resolution)  # the person away
    chair = OccupancyGrid(np.vstack([far.points, grid.points]))  # the fingers in another obstacle's model
    res = planner.plan(PlanRequest(ARM, q, goal, chair, seed=1, body_grid=far))
    assert res.status == "no_path" and "in collision (with the wheelchair's model)" in res.reason
    rng = np.random.default_rng(3)
    checker = planner.checker(ARM)
    planner.set_environment(ARM, None, None)
    for _ in range(2000):  # a configuration where the arm hits the robot itself
        q_self = rng.uniform(arm.lower, arm.upper)
        if not checker.is_valid(q_self):
            break
    else:
        pytest.skip("no self-colliding configuration drawn")
    pairs = checker.collisions(q_self)
    assert pairs and all(b != "person" for _, b in pairs)
    hand = ball(arm.gripper_pose(q_self).position, 0.06)
    res = planner.plan(PlanRequest(ARM, q_self, goal, hand, seed=1, body_grid=hand))
    assert res.status == "no_path" and "start configuration is in collision" in res.reason
