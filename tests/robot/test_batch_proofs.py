"""Batch proofs of the collision checker: never a collision called clear, and used where they should be.

The checker checks a batch row in a scene without the person (and without the
other arm or the head) only when its numpy/numba proof says the arm is clear
of them. A wrong proof would let a colliding configuration through, so every
proof is compared here with coal's exact answer, pair by pair.
"""

from __future__ import annotations

import coal
import numpy as np
import pinocchio as pin
import pytest

from app.body.occupancy import OccupancyGrid
from app.geometry import Pose, quat_from_yaw
from app.robot.above_person import Heightmap
from app.robot.arm_spheres import covering_spheres
from app.robot.batch_fk import ChainFK
from app.robot.collision import PERSON, CollisionChecker
from app.robot.ik import IKSolver
from app.robot.ik_newton import _log3, _quaternion
from app.robot.model import default_baxter


@pytest.fixture(scope="module")
def shared_checker() -> CollisionChecker:
    return CollisionChecker(default_baxter(), "right")


@pytest.fixture
def checker(shared_checker, empty_scene):
    """The module's checker, emptied after each test."""
    yield shared_checker
    empty_scene(shared_checker)


def _configurations(checker: CollisionChecker, n: int, seed: int) -> np.ndarray:
    """Random configurations, plus straight lines from home to them (the dense check's kind of batch)."""
    arm = checker.arm
    rng = np.random.default_rng(seed)
    ends = rng.uniform(arm.lower, arm.upper, (n, 7))
    lines = [np.linspace(arm.home, q, 12) for q in ends[: n // 4]]
    return np.vstack([ends, *lines])


def _group_names(checker: CollisionChecker, bit: int) -> set[str]:
    """Names of the fixed objects of group ``bit`` (0: the other arm, 1: the head)."""
    full, light = checker._scenes[0].geom, checker._scenes[1 + (1 << bit)].geom
    return {go.name for go in full.geometryObjects} - {go.name for go in light.geometryObjects} - {PERSON}


@pytest.mark.parametrize(
    "placement",
    [Pose(np.array([0.75, -0.2, 0.0])), Pose(np.array([0.6, 0.1, 0.0]), quat_from_yaw(0.7)), None],
)
def test_no_proof_ever_calls_a_colliding_configuration_clear(checker, placement, person_grid):
    if placement is not None:
        local = person_grid(1.7, 0.0, 0.0)
        checker.set_environment(OccupancyGrid(local.points, local.resolution, "person"), placement)
    Q = _configurations(checker, 400, seed=3)
    scenes = checker.scenes_for(Q)
    other_arm, head = _group_names(checker, 0), _group_names(checker, 1)
    assert other_arm and head and all(n.startswith(("left", "l_gripper")) for n in other_arm)
    for q, scene in zip(Q, scenes, strict=True):
        hit = {name for pair in checker.collisions(q) for name in pair}
        if scene > 0:
            assert PERSON not in hit
        mask = scene - 1
        if scene > 0 and mask & 1:
            assert not hit & other_arm
        if scene > 0 and mask & 2:
            assert not hit & head
    # and the batch answer is the single-configuration answer, row by row
    single = np.array([checker.is_valid(q) for q in Q])
    assert all(
        (checker.first_invalid(Q[k : k + 20]) == -1) == single[k : k + 20].all() for k in range(0, 400, 20)
    )


def test_a_reach_over_a_head_is_mostly_checked_without_the_person(checker, hat_goal, person_grid):
    """The fast path must engage: a reach from home to a goal over a person's head is proven clear."""
    grid = person_grid(1.75, 0.75)
    checker.set_environment(grid)
    solver = IKSolver(checker.arm, checker)
    ik = solver.solve(hat_goal(1.75, 0.75, above=0.21), seed=0, q_hint=checker.arm.home)  # the template's
    assert ik.ok
    Q = np.linspace(checker.arm.home, ik.q, 200)
    scenes = checker.scenes_for(Q)
    assert np.isin(scenes, [2, 4]).mean() > 0.8  # no person, no other arm
    assert (scenes == 4).mean() > 0.3  # ... and no head (not near the goal, by the head)


def test_touch_links_are_left_out_of_the_person_proof(checker, hat_goal, person_grid):
    """Fingers allowed to touch the grid may be inside it: the proof then speaks of the rest."""
    grid = person_grid(1.75, 0.75)
    checker.set_environment(grid)
    ik = IKSolver(checker.arm, checker).solve(
        hat_goal(1.75, 0.75, above=0.0), seed=0, q_hint=checker.arm.home
    )
    q = ik.q if ik.ok else None
    if q is None:  # every solution collides (as expected, the gripper in the head): take one anyway
        q = IKSolver(checker.arm, None).solve(hat_goal(1.75, 0.75, above=0.0), seed=0).q
    assert checker.scenes_for(q[None])[0] == 0  # the fingers are in the head
    checker.set_touch_links(checker.arm_objects)
    assert checker.scenes_for(q[None])[0] > 0  # nothing may not touch: nothing to prove
    checker.set_touch_links(())


def test_heightmap_window_and_top():
    res = 0.02
    column = np.array([[0.01, 0.01, z] for z in np.arange(0.01, 0.5, res)])  # one column, top at 0.5
    hm = Heightmap(column, res, max_radius=0.05)
    assert hm.window == 3
    i, j = np.floor((0.01 - hm.origin) / res).astype(int)
    assert hm.top[i, j] == pytest.approx(0.5)
    assert hm.top[i + 3, j - 3] == pytest.approx(0.5) and hm.top[i + 4, j] == -np.inf
    assert np.isneginf(hm.top[0]).all() and np.isneginf(hm.top[:, -1]).all()  # the border sees nothing


@pytest.mark.parametrize(
    "geometry",
    [coal.Cylinder(0.06, 0.27), coal.Cylinder(0.03, 0.02), coal.Box(0.02, 0.06, 0.118), coal.Sphere(0.04)],
)
def test_covering_spheres_contain_every_point_of_the_object(geometry):
    rng = np.random.default_rng(1)
    placement = pin.SE3(pin.exp3(np.array([0.3, -0.2, 0.5])), np.array([0.1, 0.0, -0.05]))
    centres, radii = covering_spheres(geometry, placement)
    if isinstance(geometry, coal.Cylinder):  # points of the surface, rims included
        a, z = rng.uniform(0, 2 * np.pi, 4000), rng.uniform(-1, 1, 4000) * geometry.halfLength
        z[:200] = np.sign(z[:200]) * geometry.halfLength
        local = np.column_stack([geometry.radius * np.cos(a), geometry.radius * np.sin(a), z])
    elif isinstance(geometry, coal.Box):  # corners and faces
        h = np.asarray(geometry.halfSide)
        local = rng.uniform(-1, 1, (4000, 3)) * h
        local[:, rng.integers(0, 3)] = h[0] * 0 + np.sign(local[:, 0]) * h[0]
        local = np.vstack([local, np.array(np.meshgrid(*[[-1, 1]] * 3)).reshape(3, -1).T * h])
    else:
        d = rng.normal(size=(4000, 3))
        local = geometry.radius * d / np.linalg.norm(d, axis=1, keepdims=True)
    pts = local @ placement.rotation.T + placement.translation
    dist = np.linalg.norm(pts[:, None, :] - centres[None], axis=2) - radii[None]
    assert (dist.min(axis=1) <= 1e-12).all()


def test_batch_joint_placements_equal_pinocchios():
    arm = default_baxter().arm("left")
    Q = np.random.default_rng(2).uniform(arm.lower, arm.upper, (30, 7))
    placements = ChainFK(arm.model).placements(Q)
    data = arm.model.createData()
    for n, q in enumerate(Q):
        pin.forwardKinematics(arm.model, data, q)
        for j, (R, p) in enumerate(placements):
            np.testing.assert_allclose(R.reshape(-1, 3, 3)[n], data.oMi[j + 1].rotation, atol=1e-12)
            np.testing.assert_allclose(p.reshape(-1, 3)[n], data.oMi[j + 1].translation, atol=1e-12)


def test_compiled_ik_kinematics_equal_pinocchios():
    baxter = default_baxter()
    for side in ("right", "left"):
        arm = baxter.arm(side)
        kernel = IKSolver(arm, None, seed_table=None, settings=_no_table()).kernel
        data = arm.model.createData()
        for q in np.random.default_rng(4).uniform(arm.lower, arm.upper, (40, 7)):
            p, R, J = kernel.placement(q)
            J_pin = pin.computeFrameJacobian(
                arm.model, data, q, arm.gripper_frame_id, pin.LOCAL_WORLD_ALIGNED
            )
            M = data.oMf[arm.gripper_frame_id]
            np.testing.assert_allclose(p, M.translation, atol=1e-12)
            np.testing.assert_allclose(R, M.rotation, atol=1e-12)
            np.testing.assert_allclose(J, J_pin, atol=1e-12)


def test_compiled_rotation_log_and_quaternion_equal_pinocchios():
    rng = np.random.default_rng(5)
    for k in range(600):
        w = rng.normal(size=3)
        angle = [1e-9, 1e-5, 0.3, 2.0, np.pi - 1e-4, np.pi - 1e-8][k % 6]
        R = pin.exp3(w / np.linalg.norm(w) * angle)
        c, out = np.zeros(4), np.zeros(3)
        _quaternion(R, c)
        expected = pin.Quaternion(R).coeffs()
        assert min(np.abs(c - expected).max(), np.abs(c + expected).max()) < 1e-12
        _log3(R, np.zeros(4), out)
        ref = pin.log3(R)
        if angle < np.pi - 1e-3:
            np.testing.assert_allclose(out, ref, atol=1e-9)
        else:  # near pi the axis' sign is arbitrary; the rotation is the same
            np.testing.assert_allclose(pin.exp3(out), R, atol=1e-7)


def _no_table():
    from app.robot.ik import IKSettings

    return IKSettings(table_seeds=0)
