"""Collision model of one arm: self-collision (SRDF-filtered), the person's grid, primitives."""

from __future__ import annotations

from typing import Any, cast

import numpy as np
import pytest

from app.body.capsules import skeleton_grid
from app.body.occupancy import OccupancyGrid
from app.body.person import PersonModel
from app.errors import InvalidInputError, UnknownNameError
from app.geometry import Pose, quat_from_yaw
from app.robot.collision import PERSON, CollisionChecker, gripper_touch_links
from app.robot.model import default_baxter
from app.robot.octree import surface_voxels

# Found by sampling and checked here: each collides with exactly one fixed part of the robot.
INTO_TORSO = np.array([-1.6, 0.9, 0.1, 2.4, 2.4, 1.1, -2.9])
INTO_PEDESTAL = np.array([0.4, 0.6, 0.2, 1.8, 2.1, -0.7, -1.9])
INTO_LEFT_ARM = np.array([1.7, 0.1, 1.9, 1.0, 0.6, 1.1, 0.1])
REACH_FORWARD = np.array([0.0, -0.3, 0.0, 0.6, 0.0, 1.0, 0.0])  # gripper ahead at chest height


@pytest.fixture(scope="module")
def checker() -> CollisionChecker:
    return CollisionChecker(default_baxter(), "right")


@pytest.fixture(autouse=True)
def _clean(checker, empty_scene):
    yield
    empty_scene(checker)


def _gripper(q) -> np.ndarray:
    return default_baxter().arm("right").gripper_pose(q).position


def test_q0_and_home_are_free(checker):
    assert checker.is_valid(np.zeros(7))
    assert checker.is_valid(checker.arm.home)
    assert checker.collisions(np.zeros(7)) == []


ROBOT_HITS = [(INTO_TORSO, "torso_0"), (INTO_PEDESTAL, "pedestal_0"), (INTO_LEFT_ARM, "left_lower_elbow_0")]


@pytest.mark.parametrize(("q", "part"), ROBOT_HITS)
def test_arm_into_the_robot_collides(checker, q, part):
    assert not checker.is_valid(q)
    pairs = checker.collisions(q)
    assert any(part in pair for pair in pairs), pairs


def test_the_other_arm_elsewhere_frees_the_arm_it_blocked():
    c = CollisionChecker(default_baxter(), "right", other_arm_q=np.array([1.5, -0.5, 0, 0.5, 0, 0, 0]))
    assert not any(n.startswith("left") for pair in c.collisions(INTO_LEFT_ARM) for n in pair)


def test_outside_joint_limits_is_invalid(checker):
    q = checker.arm.home.copy()
    q[3] = checker.upper[3] + 0.01
    assert not checker.is_valid(q)


@pytest.mark.parametrize("bad", [np.zeros(6), np.zeros((7, 1)), [0.0] * 8, np.full(7, np.nan)])
def test_malformed_configurations_raise(checker, bad):
    with pytest.raises(InvalidInputError):
        checker.is_valid(bad)
    with pytest.raises(InvalidInputError):
        checker.collisions(bad)


def test_lists_are_accepted(checker):
    assert checker.is_valid([0.0] * 7)


def test_unknown_arm_is_rejected():
    with pytest.raises(UnknownNameError):
        CollisionChecker(default_baxter(), "middle")


def test_checks_are_counted(checker):
    n = checker.checks
    for _ in range(5):
        checker.is_valid(np.zeros(7))
    assert checker.checks == n + 5


def test_gripper_inside_the_person_collides_and_only_with_the_person(checker, person_grid):
    g = _gripper(REACH_FORWARD)
    grid = person_grid(1.75, x=g[0] + 0.05, y=g[1])  # torso where the gripper is
    assert checker.is_valid(REACH_FORWARD)
    checker.set_environment(grid)
    assert not checker.is_valid(REACH_FORWARD)
    pairs = checker.collisions(REACH_FORWARD)
    assert pairs and all(PERSON in pair for pair in pairs)
    assert checker.clearance(REACH_FORWARD) <= 0.0


def test_set_environment_pose_moves_the_person(checker):
    g = _gripper(REACH_FORWARD)
    local = skeleton_grid(PersonModel(1.75).skeleton_person_frame())
    grid = OccupancyGrid(local.points, local.resolution, frame="person")
    checker.set_environment(grid, Pose(np.array([g[0] + 0.05, g[1], 0.0])))
    assert not checker.is_valid(REACH_FORWARD)
    checker.set_environment_pose(Pose(np.array([g[0] + 0.8, g[1], 0.0]), quat_from_yaw(0.3)))
    assert checker.is_valid(REACH_FORWARD)
    far = checker.clearance(REACH_FORWARD)
    assert 0.3 < far < 1.0
    checker.set_environment_pose(Pose(np.array([g[0] + 0.05, g[1], 0.0])))
    assert not checker.is_valid(REACH_FORWARD)


def test_the_other_arms_placement_of_the_person_is_copied_as_if_computed(checker):
    """Both arms' checkers of a feasible set hold one grid: the second copies the first's placement."""
    local = skeleton_grid(PersonModel(1.75).skeleton_person_frame())
    grid = OccupancyGrid(local.points, local.resolution, frame="person")
    left, right = CollisionChecker(default_baxter(), "left"), checker
    other_grid = OccupancyGrid(local.points + local.resolution / 2, local.resolution, frame="person")
    for source_grid in (grid, other_grid):  # the same grid: copied; another: computed (its own offset)
        right.set_environment(source_grid, Pose())
        left.set_environment(grid, Pose())
        for x, y, yaw in [(0.6, 0.0, 0.0), (0.75, -0.2, 0.4), (0.9, 0.3, -0.7)]:
            T = Pose(np.array([x, y, 0.0]), quat_from_yaw(yaw))
            left.set_environment_pose(T)
            computed = (left.geom.geometryObjects[left._person].placement, left._R_oct_base, left._t_oct_base)
            right.set_environment_pose(T)
            left.set_environment_pose(Pose(np.array([0.0, 5.0, 0.0])))  # elsewhere first
            left.set_environment_pose_from(right)
            copied = (left.geom.geometryObjects[left._person].placement, left._R_oct_base, left._t_oct_base)
            assert computed[0] == copied[0]
            np.testing.assert_array_equal(computed[1], copied[1])
            np.testing.assert_array_equal(computed[2], copied[2])
    right.set_environment(None)


def test_asking_first_about_the_last_contact_changes_no_answer(checker, person_grid):
    """Configurations around one that reaches into the person, valid and not, in a random order."""
    g = _gripper(REACH_FORWARD)
    grid = person_grid(x=g[0] + 0.12, y=g[1])
    fast = CollisionChecker(default_baxter(), "right")
    fast.contact_first = True
    rng = np.random.default_rng(4)
    qs = [REACH_FORWARD + rng.normal(scale=0.25, size=7) for _ in range(300)]
    answers = []
    for c in (checker, fast):
        c.set_environment(grid)
        answers.append([c.is_valid(q) for q in qs])
    assert 30 < sum(answers[0]) < 270, "both answers, often"
    assert answers[1] == answers[0]
    assert fast._contact >= 0 or answers[1][-1]


def test_clearance_grows_with_distance_and_is_infinite_without_a_person(checker, person_grid):
    assert checker.clearance(REACH_FORWARD) == float("inf")
    g = _gripper(REACH_FORWARD)
    near, far = (
        (checker.set_environment(person_grid(1.75, x=g[0] + d, y=g[1])), checker.clearance(REACH_FORWARD))[1]
        for d in (0.35, 0.6)
    )
    assert 0.0 < near < far
    assert far - near == pytest.approx(0.25, abs=0.03)


def test_voxels_sit_where_the_grid_says(checker):
    """The octree's cells are centred on the grid's voxel centres (no half-voxel shift)."""
    pts = np.array([[0.50, -0.20, 1.00], [0.52, -0.20, 1.00], [0.50, -0.22, 1.04]])
    checker.set_environment(OccupancyGrid(pts, 0.02))
    boxes = np.array(checker._octree.toBoxes())[:, :3] + checker._grid_offset
    assert np.allclose(np.sort(boxes, axis=0), np.sort(pts, axis=0), atol=1e-6)


def test_empty_grid_or_none_means_no_person(checker, person_grid):
    g = _gripper(REACH_FORWARD)
    checker.set_environment(person_grid(1.75, x=g[0] + 0.05, y=g[1]))
    checker.set_environment(OccupancyGrid(np.zeros((0, 3))))
    assert checker.is_valid(REACH_FORWARD)
    checker.set_environment(person_grid(1.75, x=g[0] + 0.05, y=g[1]))
    checker.set_environment(None)
    assert checker.is_valid(REACH_FORWARD)


def test_malformed_environments_raise(checker):
    local = OccupancyGrid(np.zeros((3, 3)), frame="person")
    with pytest.raises(InvalidInputError, match="T_world_grid"):
        checker.set_environment(local)
    with pytest.raises(InvalidInputError, match="frame"):
        checker.set_environment(OccupancyGrid(np.zeros((3, 3)), frame="camera"))
    with pytest.raises(InvalidInputError):
        checker.set_environment(cast(Any, np.zeros((3, 3))))  # points, not an OccupancyGrid
    with pytest.raises(InvalidInputError):
        checker.set_environment_pose(cast(Any, np.eye(4)))  # a matrix, not a Pose
    with pytest.raises(InvalidInputError):
        OccupancyGrid(np.array([[0.0, np.nan, 1.0]]))


def test_a_box_around_the_gripper_collides(checker):
    g = _gripper(REACH_FORWARD)
    checker.set_primitives(boxes=[(Pose(g), np.array([0.05, 0.05, 0.05]))])
    assert not checker.is_valid(REACH_FORWARD)
    assert any("box_0" in pair for pair in checker.collisions(REACH_FORWARD))
    checker.set_primitives(boxes=[(Pose(g + [0.0, 0.0, 0.5]), np.array([0.05, 0.05, 0.05]))])
    assert checker.is_valid(REACH_FORWARD)


def test_a_sphere_on_the_gripper_collides(checker):
    checker.set_primitives(spheres=[(_gripper(REACH_FORWARD), 0.03)])
    assert not checker.is_valid(REACH_FORWARD)


BAD_BOXES = [
    [(Pose(), np.array([0.1, 0.1]))],
    [(Pose(), np.array([0.1, -0.1, 0.1]))],
    [(np.eye(4), np.ones(3))],
    [1],
]
BAD_SPHERES = [[(np.zeros(3), -1.0)], [(np.zeros(2), 0.1)], [(np.full(3, np.nan), 0.1)]]


@pytest.mark.parametrize("boxes", BAD_BOXES)
def test_malformed_boxes_raise(checker, boxes):
    with pytest.raises(InvalidInputError):
        checker.set_primitives(boxes=boxes)


@pytest.mark.parametrize("spheres", BAD_SPHERES)
def test_malformed_spheres_raise(checker, spheres):
    with pytest.raises(InvalidInputError):
        checker.set_primitives(spheres=spheres)


def test_touch_links_may_touch_the_person_but_nothing_else(checker, person_grid):
    g = _gripper(REACH_FORWARD)
    grid = person_grid(1.75, x=g[0] + 0.05, y=g[1])
    checker.set_environment(grid)
    touching = sorted({a for a, b in checker.collisions(REACH_FORWARD)})
    checker.set_touch_links(touching)
    assert checker.is_valid(REACH_FORWARD)
    checker.set_primitives(spheres=[(g, 0.03)])  # primitives stay checked
    assert not checker.is_valid(REACH_FORWARD)
    checker.set_primitives()
    checker.set_touch_links(())
    assert not checker.is_valid(REACH_FORWARD)


def test_gripper_touch_links_are_arm_objects(checker):
    links = gripper_touch_links("right")
    assert set(links) <= set(checker.arm_objects)
    assert any("finger" in n for n in links)
    checker.set_touch_links(links)
    with pytest.raises(InvalidInputError, match="unknown arm objects"):
        checker.set_touch_links(["nose"])


def test_surface_voxels_give_the_same_answers_as_the_solid_grid(person_grid):
    b = default_baxter()
    surface, solid = CollisionChecker(b, "right"), CollisionChecker(b, "right")
    g = _gripper(REACH_FORWARD)
    grid = person_grid(1.75, x=g[0] + 0.1, y=g[1])
    surface.set_environment(grid)
    solid.set_environment(grid, keep_interior=True)
    assert len(surface._octree.toBoxes()) < len(grid) / 2
    rng = np.random.default_rng(0)
    qs = REACH_FORWARD + rng.normal(0.0, 0.3, size=(400, 7))  # sweeping into and through the body
    answers = [(surface.is_valid(q), solid.is_valid(q)) for q in np.clip(qs, surface.lower, surface.upper)]
    assert all(a == b for a, b in answers)
    assert 50 < sum(not b for _, b in answers) < 350  # both kinds of answer were exercised


def test_surface_of_a_filled_cube_is_its_faces():
    k = np.arange(5) * 0.02
    cube = np.stack(np.meshgrid(k, k, k, indexing="ij"), -1).reshape(-1, 3) + [0.4, -0.2, 1.0]
    surf = surface_voxels(cube, 0.02)
    assert len(surf) == 5**3 - 3**3
    assert len(surface_voxels(cube + 0.003, 0.02)) == len(surf)  # any lattice offset
    jittered = cube + np.random.default_rng(0).normal(0.0, 0.003, cube.shape)
    assert len(surface_voxels(jittered, 0.02)) == len(cube)  # not on a lattice: kept whole


@pytest.mark.parametrize("frame", ["r_gripper_l_finger_tip", "r_gripper_r_finger_tip", "r_gripper_l_finger"])
def test_the_finger_box_covers_the_fingers(checker, frame):
    arm = default_baxter().arm("right")
    for q in (REACH_FORWARD, checker.arm.home):
        tip = arm.frame_pose(q, frame).position
        checker.set_primitives(spheres=[(tip, 0.003)])
        assert ("right_gripper_fingers", "sphere_0") in checker.collisions(q)


def _batch_agrees(checker: CollisionChecker, Q: np.ndarray) -> bool:
    single = np.array([checker.is_valid(q) for q in Q])
    expected = int(np.flatnonzero(~single)[0]) if (~single).any() else -1
    rows = all((checker.first_invalid(Q[k : k + 1]) == -1) == single[k] for k in range(len(Q)))
    return checker.first_invalid(Q) == expected and rows


def test_batch_check_gives_the_same_answers_after_every_scene_change(checker):
    """first_invalid (with its batch proofs and lighter scenes) must never disagree with is_valid."""
    rng = np.random.default_rng(3)
    arm = default_baxter().arm("right")
    Q = np.vstack(
        [np.linspace(arm.home, REACH_FORWARD, 20), rng.uniform(arm.lower - 0.1, arm.upper + 0.1, (40, 7))]
    )
    g = _gripper(REACH_FORWARD)
    local = skeleton_grid(PersonModel(1.75).skeleton_person_frame())
    grid = OccupancyGrid(local.points, local.resolution, frame="person")
    assert _batch_agrees(checker, Q)
    checker.set_environment(grid, Pose(np.array([g[0] + 0.05, g[1], 0.0])))
    assert checker.first_invalid(REACH_FORWARD[None]) == 0 and _batch_agrees(checker, Q)
    checker.set_environment_pose(Pose(np.array([g[0] + 0.8, g[1], 0.0]), quat_from_yaw(0.3)))
    assert checker.first_invalid(REACH_FORWARD[None]) == -1 and _batch_agrees(checker, Q)
    checker.set_environment_pose(Pose(np.array([g[0] + 0.05, g[1], 0.0])))
    checker.set_touch_links(checker.arm_objects)
    assert checker.first_invalid(REACH_FORWARD[None]) == -1 and _batch_agrees(checker, Q)
    checker.set_touch_links(())
    checker.set_primitives(boxes=[(Pose(g), np.full(3, 0.05))])
    assert _batch_agrees(checker, Q)
    checker.set_environment(None)
    checker.set_primitives()
    assert _batch_agrees(checker, Q)


def test_batch_check_refuses_malformed_batches(checker):
    with pytest.raises(InvalidInputError, match=r"\(N, 7\)"):
        checker.first_invalid(np.zeros((3, 6)))
    with pytest.raises(InvalidInputError, match="finite"):
        checker.first_invalid(np.full((2, 7), np.nan))
