"""IK for pose goals with the paper's per-dimension tolerances."""

from __future__ import annotations

import copy
from typing import Any, cast

import numpy as np
import pytest

from app.errors import InvalidInputError
from app.geometry import Pose
from app.robot.collision import CollisionChecker, gripper_touch_links
from app.robot.ik import IKSettings, IKSolver
from app.robot.model import default_baxter
from app.tasks.goals import PoseGoal

HAT_TOL = np.array([0.02, 0.02, 0.02, 0.05, 0.05, 0.05, 0.05])  # the hat goal's (conftest's hat_goal)
TIGHT_TOL = np.array([0.01, 0.01, 0.01, 0.02, 0.02, 0.02, 0.02])  # goal_at's default


@pytest.fixture(scope="module")
def checker() -> CollisionChecker:
    return CollisionChecker(default_baxter(), "right")


@pytest.fixture(scope="module")
def solver(checker, small_table) -> IKSolver:
    return IKSolver(default_baxter().arm("right"), checker, seed_table=small_table())


@pytest.fixture(autouse=True)
def _clean(checker, empty_scene):
    yield
    empty_scene(checker)


def _reachable_configurations(n: int, seed: int) -> list[np.ndarray]:
    """Random self-collision-free configurations, a little inside the joint limits."""
    c = CollisionChecker(default_baxter(), "right")
    rng = np.random.default_rng(seed)
    lo, hi = c.lower + 0.1, c.upper - 0.1
    out = []
    while len(out) < n:
        q = rng.uniform(lo, hi)
        if c.is_valid(q):
            out.append(q)
    return out


def test_round_trip_on_random_reachable_poses(solver, goal_at):
    qs = _reachable_configurations(40, seed=3)
    results = [solver.solve(goal_at(q), seed=1) for q in qs]
    assert sum(r.ok for r in results) >= 39
    arm = default_baxter().arm("right")
    for q, r in zip(qs, results, strict=True):
        if r.ok:
            assert goal_at(q).is_satisfied_by(arm.gripper_pose(r.q))
            assert goal_at(q).is_satisfied_by(r.pose)
            assert np.all(r.errors <= TIGHT_TOL)
            assert arm.within_limits(r.q)


def test_a_goal_given_with_minus_q_is_the_same_goal(solver, goal_at):
    q = _reachable_configurations(1, seed=5)[0]
    goal = goal_at(q)
    flipped = PoseGoal("right", Pose(goal.pose.position, -np.asarray(goal.pose.quat)), goal.tolerance)
    a, b = solver.solve(goal, seed=2), solver.solve(flipped, seed=2)
    assert a.ok and b.ok
    assert np.allclose(a.q, b.q)
    assert flipped.is_satisfied_by(default_baxter().arm("right").gripper_pose(b.q))


def test_same_seed_same_answer(checker, goal_at, small_table):
    goal = goal_at(_reachable_configurations(1, seed=6)[0])
    arm = default_baxter().arm("right")
    runs = [IKSolver(arm, checker, seed_table=small_table()).solve(goal, seed=4) for _ in "ab"]
    assert runs[0].ok and np.array_equal(runs[0].q, runs[1].q)
    assert runs[0].iterations == runs[1].iterations


def test_random_restarts_alone_also_solve(checker, goal_at):
    solver = IKSolver(default_baxter().arm("right"), checker, IKSettings(table_seeds=0, time_budget_s=1.0))
    goal = goal_at(_reachable_configurations(1, seed=8)[0])
    res = solver.solve(goal, seed=0)
    assert res.ok and solver.table is None


def test_a_hint_that_already_solves_is_returned_at_once(solver, goal_at):
    q = _reachable_configurations(1, seed=9)[0]
    res = solver.solve(goal_at(q), q_hint=q)
    assert res.ok and res.restarts == 0 and res.iterations == 1
    assert np.allclose(res.q, q)


def test_out_of_reach_is_answered_without_iterating(solver):
    goal = PoseGoal("right", Pose(np.array([3.0, -0.3, 1.2])), HAT_TOL, "far")
    res = solver.solve(goal)
    assert res.status == "out_of_reach"
    assert res.q is None and res.iterations == 0 and res.restarts == 0
    assert "reaches" in res.message


def test_every_solution_in_collision_is_reported_as_such(solver, checker, goal_at):
    q = _reachable_configurations(1, seed=10)[0]
    goal = goal_at(q)
    checker.set_primitives(spheres=[(goal.pose.position, 0.08)])  # something where the gripper must go
    res = solver.solve(goal)
    assert res.status == "in_collision" and res.q is None
    assert "collide" in res.message


def test_a_pose_reachable_only_beyond_the_limits_is_joint_limits(checker, goal_at):
    arm = copy.copy(default_baxter().arm("right"))
    arm.lower, arm.upper = arm.lower.copy(), arm.upper.copy()
    arm.lower[3], arm.upper[3] = 1.0, 1.1  # the elbow barely bends: the wrist stays at one distance
    q = np.array([0.0, -0.3, 0.0, 1.6, 0.0, 0.8, 0.0])
    goal = goal_at(q)
    res = IKSolver(arm, None, IKSettings(table_seeds=0, max_restarts=10, time_budget_s=1.0)).solve(goal)
    assert res.status == "joint_limits", res.message
    assert np.all(np.isfinite(res.errors))


def test_solutions_respect_the_joint_limits_near_them(goal_at, small_table):
    solver = IKSolver(default_baxter().arm("right"), None, seed_table=small_table())
    lo, hi = solver.arm.lower, solver.arm.upper
    q = (lo + hi) / 2
    q[1], q[5] = lo[1] + 0.02, hi[5] - 0.02  # a pose reached with joints at their limits
    res = solver.solve(goal_at(q, tol=HAT_TOL), seed=3)
    assert res.ok and np.all(res.q >= lo) and np.all(res.q <= hi)


@pytest.mark.parametrize("height", [1.62, 1.83])
def test_hat_goal_is_reachable_collision_free_for_some_placement(
    solver, checker, height, hat_goal, person_grid
):
    """The paper's goal against the person's inflated grid; the gripper may touch (it holds the hat)."""
    checker.set_touch_links(gripper_touch_links("right"))
    found = []
    for x in (0.6, 0.7, 0.8, 0.9):
        checker.set_environment(person_grid(height, x=x))
        res = solver.solve(hat_goal(height, x), seed=0)
        if res.ok:
            assert checker.is_valid(res.q)
            found.append(x)
    assert found, "no placement in front of the robot lets Baxter reach the hat goal"


@pytest.mark.parametrize("height", [1.62, 1.83])
def test_template_hat_goal_above_the_crown_is_reachable_without_touching(
    solver, checker, height, hat_goal, person_grid
):
    """models/tasks/hat.toml: 0.21 m above the head joint, 10 cm above the crown; nothing may touch."""
    found = []
    for x in (0.6, 0.7, 0.8, 0.9):
        checker.set_environment(person_grid(height, x=x))
        res = solver.solve(hat_goal(height, x, above=0.21), seed=0)
        if res.ok:
            assert checker.is_valid(res.q)
            found.append(x)
    assert found


def test_hat_goal_inside_the_inflated_head_is_in_collision_without_touch_links(
    solver, checker, hat_goal, person_grid
):
    checker.set_environment(person_grid(1.75, x=0.8))
    res = solver.solve(hat_goal(1.75, 0.8), seed=0)
    assert res.status == "in_collision"


def test_bad_input_is_rejected(solver, goal_at):
    with pytest.raises(InvalidInputError):
        PoseGoal("right", Pose(np.array([0.5, np.nan, 1.0])), HAT_TOL)
    with pytest.raises(InvalidInputError, match="left arm"):
        solver.solve(PoseGoal("left", Pose(np.array([0.5, 0.3, 1.0])), HAT_TOL))
    with pytest.raises(InvalidInputError, match="PoseGoal"):
        solver.solve(cast(Any, Pose(np.array([0.5, 0.3, 1.0]))))  # a Pose where a PoseGoal belongs
    with pytest.raises(InvalidInputError, match="q_hint"):
        solver.solve(goal_at(np.zeros(7)), q_hint=np.zeros(6))
    with pytest.raises(InvalidInputError, match="q_hint"):
        solver.solve(goal_at(np.zeros(7)), q_hint=np.full(7, np.nan))


def test_checker_of_the_other_arm_is_rejected(small_table):
    with pytest.raises(InvalidInputError, match="arm"):
        left = CollisionChecker(default_baxter(), "left")
        IKSolver(default_baxter().arm("right"), left, seed_table=small_table())


def test_left_arm_solves_mirrored_goals(goal_at, small_table):
    b = default_baxter()
    solver = IKSolver(b.arm("left"), CollisionChecker(b, "left"), seed_table=small_table("left"))
    q = np.array([0.3, -0.4, -0.5, 1.2, 0.3, 0.9, 0.2])
    res = solver.solve(goal_at(q, "left"), seed=0)
    assert res.ok


@pytest.mark.parametrize(
    "bad",
    [
        {"max_restarts": -1},
        {"max_iterations": 0},
        {"damping": 0.0},
        {"time_budget_s": float("nan")},
        {"position_margin": 1.5},
        {"table_seeds": 2.5},
    ],
)
def test_bad_settings_are_rejected(bad):
    with pytest.raises(InvalidInputError, match="IKSettings"):
        IKSettings(**bad)


def test_swivel_retries_hold_the_pose_and_move_the_elbow(goal_at, small_table):
    """After a colliding solution the solver tries the same pose with the elbow swung either way."""
    arm = default_baxter().arm("right")
    q = np.array([0.2, -0.6, 0.3, 1.5, -0.2, 1.0, 0.1])
    goal = goal_at(q, tol=HAT_TOL)
    solver = IKSolver(arm, None, seed_table=small_table())
    elbow = arm.frame_pose(q, "right_lower_elbow").position
    starts = solver._swivelled(q)
    assert len(starts) == 2 * solver.settings.swivel_retries
    moved = []
    for q0 in starts:
        res = solver.solve(goal, q_hint=q0)
        assert res.ok and goal.is_satisfied_by(arm.gripper_pose(res.q))
        moved.append(np.linalg.norm(arm.frame_pose(res.q, "right_lower_elbow").position - elbow))
    assert max(moved) > 0.1  # the elbow really swings (metres)
    assert max(abs(arm.gripper_pose(s).position - goal.pose.position).max() for s in starts[-2:]) < 0.1


def test_alternatives_are_distinct_collision_free_solutions_of_the_goal(
    solver, checker, goal_at, small_table
):
    q = _reachable_configurations(1, seed=11)[0]
    goal = goal_at(q, tol=HAT_TOL)
    alts = list(solver.alternatives(goal, 12))
    assert alts and all(goal.is_satisfied_by(solver.arm.gripper_pose(a)) for a in alts)
    assert all(checker.is_valid(a) and solver.arm.within_limits(a) for a in alts)
    assert all(np.abs(a - b).max() >= 1e-3 for i, a in enumerate(alts) for b in alts[:i])
    assert all(np.array_equal(a, b) for a, b in zip(alts, solver.alternatives(goal, 12), strict=True))
    # Nearest a configuration first: the same solutions in another order, the skipped one left out.
    by_distance = list(solver.alternatives(goal, 12, near=alts[-1], skip=(alts[0],)))

    def among(q, qs):
        return any(np.abs(q - o).max() < 1e-3 for o in qs)

    assert all(among(a, alts) and not among(a, alts[:1]) for a in by_distance)
    assert all(among(a, by_distance) for a in alts[1:])
    no_checker = IKSolver(solver.arm, None, seed_table=small_table())
    assert list(no_checker.alternatives(goal, 12)) == [] and list(solver.alternatives(goal, 0)) == []
    with pytest.raises(InvalidInputError, match="left"):
        solver.alternatives(PoseGoal("left", goal.pose, goal.tolerance, "wrong arm"), 3)


FIRST_SOLVE = """
import numpy as np
from app.body.capsules import skeleton_grid
from app.body.person import PersonModel, Placement
from app.geometry import Pose
from app.robot.collision import CollisionChecker
from app.robot.ik import IKSolver
from app.robot.model import default_baxter
from app.skeleton import JOINT_INDEX
from app.tasks.goals import PoseGoal
checker = CollisionChecker(default_baxter(), "right")
person = PersonModel(1.75).skeleton(Placement(0.75, 0.0))
checker.set_environment(skeleton_grid(person))
# the hat goal 21 cm above the head, the gripper pointing along world +x
at = Pose(person[JOINT_INDEX["head"]] + [0.0, 0.0, 0.21], np.array([0.0, 0.70710678, 0.0, 0.70710678]))
goal = PoseGoal("right", at, np.array([0.02, 0.02, 0.02, 0.05, 0.05, 0.05, 0.05]), "hat")
# the first solution found collides: the second attempt comes after the time the first one took
solver = IKSolver(checker.arm, checker)
print(solver.solve(goal, seed=0, q_hint=checker.arm.home).status)
"""


@pytest.mark.slow
def test_the_first_solve_in_a_fresh_process_is_not_cut_short_by_loading_the_compiled_kernel():
    """Loading numba's kernel takes 0.2 s or more; inside the first solve it would eat its 50 ms budget."""
    import subprocess
    import sys
    from pathlib import Path

    root = Path(__file__).resolve().parents[2]
    run = [sys.executable, "-c", FIRST_SOLVE]
    out = subprocess.run(run, capture_output=True, text=True, cwd=root, timeout=300)
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip() == "ok"


@pytest.mark.parametrize("hint_at_goal", [False, True])
def test_the_compiled_first_attempt_is_the_generators_first_seed_run(solver, hint_at_goal, goal_at):
    """The fast path must start where the general loop would (the hint only when it is nearer)."""
    q_goal = np.array([0.3, -0.4, 0.2, 0.9, -0.1, 0.8, 0.2])
    goal = goal_at(q_goal, tol=HAT_TOL)
    hint = q_goal + 0.01 if hint_at_goal else solver.arm.home
    target = solver._target(goal)
    prepared = solver._hint(hint)
    q, ok, it = solver._first_attempt(target, prepared)
    residual = solver.kernel.residual
    first_seed = next(solver._seeds(target, 0, prepared))
    assert np.array_equal(first_seed, np.clip(hint, solver.arm.lower, solver.arm.upper)) == hint_at_goal
    q_ref, ok_ref, it_ref = solver.kernel.run(first_seed, target)
    assert ok == ok_ref and it == it_ref and np.array_equal(q, q_ref)
    assert residual == solver.kernel.residual


def test_the_first_attempts_seed_search_bounded_by_the_hint_picks_the_generators_seed(solver, goal_at):
    """The nearest table seed is looked for only within the hint's distance (a hint near the goal
    prunes the tree): over hints from at the goal to far from it, the first attempt still starts
    from the generator's first seed, the hint or the table's nearest, as often one as the other."""
    rng = np.random.default_rng(11)
    starts = {"hint": 0, "table": 0}
    for q_goal in _reachable_configurations(12, seed=21):
        goal = goal_at(q_goal, tol=HAT_TOL)
        target = solver._target(goal)
        for scale in (0.0, 0.02, 0.05, 0.1, 0.2, 0.4, 0.8):
            prepared = solver._hint(q_goal + scale * rng.standard_normal(7))
            q, ok, it = solver._first_attempt(target, prepared)
            first_seed = next(solver._seeds(target, 0, prepared))
            starts["hint" if np.array_equal(first_seed, prepared[0]) else "table"] += 1
            q_ref, ok_ref, it_ref = solver.kernel.run(first_seed, target)
            assert ok == ok_ref and it == it_ref and np.array_equal(q, q_ref), (scale, q_goal)
    assert min(starts.values()) >= 10, starts


def test_find_answers_as_solve_does_with_hints_per_slot(solver, checker, goal_at):
    """The feasible set's lean call: solve's q where it succeeds, None where it fails (out of reach,
    every solution colliding, no convergence), whatever hints came before in other slots."""
    qs = _reachable_configurations(12, seed=11)
    goals = [goal_at(q, tol=HAT_TOL) for q in qs]
    goals.append(PoseGoal("right", Pose(np.array([3.0, -0.3, 1.2])), HAT_TOL, "far"))
    hints = [None, *qs[:6], *(q + 0.3 for q in qs[6:])]
    answered = {"ok": 0, "failed": 0}
    for scene in (False, True):
        if scene:  # something where the first goals' grippers must go
            checker.set_primitives(spheres=[(g.pose.position, 0.08) for g in goals[:4]])
        for k, (goal, hint) in enumerate(zip(goals, hints, strict=True)):
            ref = solver.solve(goal, seed=3, q_hint=hint)
            target = solver.target_of(goal.pose.position, goal.pose.quat, goal.tolerance)
            q = solver.find(target, 3, hint, slot=k % 3)
            assert (q is None) == (not ref.ok), (k, ref.status)
            if ref.ok:
                assert np.array_equal(q, ref.q)
            answered["ok" if ref.ok else "failed"] += 1
    assert answered["ok"] >= 12 and answered["failed"] >= 4
