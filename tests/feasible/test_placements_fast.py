"""The feasible set's shortcuts give the answers of checking every placement on its own.

P is built with the goals moved rigidly with the person, a reach precheck for
every placement at once and a sphere proof that the arm's home is clear of the
person; these tests compare each shortcut with the plain check (the person's
skeleton and body state at the placement, the template instantiated on it,
coal asked about the home configuration), on a small lattice, for a standing
hat and a seated sleeve.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest
from scipy.spatial import cKDTree

from app.body.capsules import skeleton_grid
from app.body.person import PersonModel, Placement, wheelchair
from app.feasible.placements import BodySize, FeasibleSetParams, _PlacementChecker
from app.geometry import Pose, quat_from_yaw
from app.planning.padding import pad_grid
from app.robot.octree import surface_voxels
from app.skeleton import SkeletonFrame
from app.tasks.loader import load_template
from app.tasks.template import instantiate
from app.vision.body_parts import body_state

LATTICE = FeasibleSetParams(
    x_range=(0.45, 1.35), y_range=(-0.5, 0.3), yaw_range_deg=(-40, 40), n_x=7, n_y=5, n_yaw=3
)
CASES = [("hat", BodySize(1.7, False)), ("jacket_sleeve", BodySize(1.6, True))]


def _plain_check(checker: _PlacementChecker, i: int) -> bool:
    """The check as it was before the shortcuts: everything at the placement itself."""
    x, y, yaw = checker.placements[i]
    T = Pose(np.array([x, y, 0.0]), quat_from_yaw(yaw))
    for arm, c in checker.checkers.items():
        c.set_environment_pose(T)
        if not c.is_valid(checker.home[arm]):
            return False
    state = body_state(SkeletonFrame(0.0, checker.person.skeleton(Placement(x, y, yaw), *checker.arms)))
    for goal in instantiate(checker.template, state):
        if checker.quick[goal.arm].solve(goal, seed=checker.params.ik_seed).status != "ok":
            return False
    return True


def _checker(name: str, body: BodySize) -> _PlacementChecker:
    return _PlacementChecker(
        load_template(name), PersonModel(body.height_m, body.seated), LATTICE.candidates(), LATTICE
    )


@pytest.mark.parametrize("name, body", CASES)
def test_every_placement_gets_the_plain_checks_answer(name, body):
    checker = _checker(name, body)
    fast = np.array([checker.check(i, thorough=False, hint=None) for i in range(LATTICE.n_candidates)])
    plain = np.array([_plain_check(checker, i) for i in range(LATTICE.n_candidates)])
    assert fast.any() and not fast.all(), "a lattice where some placements fail and some do not"
    np.testing.assert_array_equal(fast, plain)


@pytest.mark.parametrize("name, body", CASES)
def test_home_proven_clear_only_where_coal_finds_no_contact_with_the_person(name, body):
    checker = _checker(name, body)
    for arm, c in checker.checkers.items():
        proven = checker._home_proven[arm]
        assert proven.sum() > LATTICE.n_candidates // 4, "the proof should spare most coal calls"
        for i in np.flatnonzero(proven):
            x, y, yaw = checker.placements[i]
            c.set_environment_pose(Pose(np.array([x, y, 0.0]), quat_from_yaw(yaw)))
            assert not any("person" in pair for pair in c.collisions(checker.home[arm])), checker.placements[
                i
            ]


def test_goals_out_of_the_arms_reach_are_refused_without_ik():
    checker = _checker("hat", BodySize(1.7, False))
    far = checker.placements[:, 0] >= 1.3
    assert not checker.reachable[far].any()
    assert checker.reachable[checker.placements[:, 0] <= 0.8].any()


@pytest.mark.parametrize("name, body", CASES)
def test_home_proof_asks_the_tree_only_near_the_person_with_the_same_answers(name, body):
    """The home proof's bounding-box shortcut gives the mask of asking the tree about every sphere."""
    checker = _checker(name, body)
    boxes = wheelchair().boxes if body.seated else ()
    person_frame = checker.person.skeleton_person_frame(*checker.arms)
    raw = skeleton_grid(person_frame, LATTICE.grid_resolution, LATTICE.grid_margin, boxes)
    padded = pad_grid(raw, LATTICE.padding_voxels)
    tree = cKDTree(surface_voxels(padded.points, padded.resolution))
    for arm, c in checker.checkers.items():
        data = c.model.createData()
        pin.forwardKinematics(c.model, data, checker.home[arm])
        s = c.arm_spheres
        centres = np.array(
            [data.oMi[int(j) + 1].act(np.asarray(p)) for j, p in zip(s.joint, s.local, strict=True)]
        )
        world = (c.baxter.T_world_base.rotation @ centres.T).T + c.baxter.T_world_base.position
        need = s.radii + padded.resolution * (0.5 * np.sqrt(3.0) + 1.0)
        expected = np.zeros(LATTICE.n_candidates, dtype=bool)
        for i in np.flatnonzero(checker.reachable):
            x, y, yaw = checker.placements[i]
            dx, dy = world[:, 0] - x, world[:, 1] - y
            local = np.stack(
                [np.cos(yaw) * dx + np.sin(yaw) * dy, -np.sin(yaw) * dx + np.cos(yaw) * dy, world[:, 2]], -1
            )
            expected[i] = bool((tree.query(local)[0] > need).all())
        assert expected.any() and not expected[checker.reachable].all(), "proven and unproven placements"
        np.testing.assert_array_equal(checker._home_proven[arm], expected)


@pytest.mark.parametrize("height, seated", [(1.7, False), (1.6, True)])
def test_visibility_moved_into_the_camera_frame_in_pieces_is_that_of_one_product(height, seated):
    from app.feasible.placements import visible_mask
    from app.vision.camera import load_camera
    from app.vision.frames import TrackerRange

    person, placements = PersonModel(height, seated), FeasibleSetParams().candidates()
    mask = visible_mask(person, placements)
    local = person.skeleton(Placement(0.0, 0.0, 0.0))
    world = np.concatenate([person.skeleton(Placement(*p)) for p in placements[::7]])
    cam, rng = load_camera().to_camera_points(world).reshape(-1, len(local), 3), TrackerRange()
    lo, hi = rng.camera_depth
    m = 0.1
    z, lateral = cam[..., 2], np.abs(cam[..., :2]).max(axis=-1)
    expected = ((z >= lo + m) & (z <= hi - m) & (lateral <= rng.camera_lateral - m)).all(axis=1)
    assert expected.any() and not expected.all()
    np.testing.assert_array_equal(mask[::7], expected)


@pytest.mark.parametrize("shape", [(23, 29, 15), (3, 3, 3), (1, 4, 2), (7, 5, 1)])
def test_lattice_neighbours_by_index_arithmetic_are_those_of_unravelled_indices(shape):
    from app.feasible.placements import _neighbours

    for i in range(shape[0] * shape[1] * shape[2]):
        idx, expected = np.unravel_index(i, shape), []
        for axis in range(3):
            for d in (-1, 1):
                j = list(idx)
                j[axis] += d
                if 0 <= j[axis] < shape[axis]:
                    expected.append(int(np.ravel_multi_index(j, shape)))
        assert _neighbours(i, shape) == expected  # the order too: a frontier cell's hint is its first


def _reference_first_attempt(kernel, table, target, hint):
    """The IK's first attempt as before its seed search was bounded: the generator's first query's
    nearest table seeds, the hint when it is no farther than the nearest, one Newton run from it."""
    from app.robot.ik import FIRST_TABLE_QUERY
    from app.robot.seeds import pose_features

    x = pose_features(target.p, target.R)
    d, idx = table.tree.query(x, FIRST_TABLE_QUERY)
    start = table.q[idx[0]]
    if hint is not None and float((hint[1] - x) @ (hint[1] - x)) <= d[0] ** 2:
        start = hint[0]
    return kernel.run(start, target)


@pytest.mark.parametrize(
    "name, body", [("backpack", BodySize(1.7, False)), ("jacket_sleeve", BodySize(1.85, False))]
)
def test_a_build_gives_the_set_of_a_build_without_this_speed_ups_shortcuts(name, body, monkeypatch):
    """A small lattice built as today and as a reference build with the IK's first seed found by an
    unbounded search, every collision check from the whole scene, each arm's person placed by its
    own checker and the CPU clock read at every budget check: the same set, cell for cell."""
    from app.budget import Budget
    from app.feasible.placements import build_feasible_set
    from app.robot.collision import CollisionChecker
    from app.robot.ik_newton import NewtonKernel

    params = FeasibleSetParams(
        x_range=(0.5, 1.0), y_range=(-0.3, 0.3), yaw_range_deg=(-30, 30), n_x=6, n_y=5, n_yaw=3
    )
    fast = build_feasible_set(name, body, params, workers=1)
    monkeypatch.setattr(NewtonKernel, "first_from_table", _reference_first_attempt)
    monkeypatch.setattr(
        CollisionChecker, "set_environment_pose_from", lambda c, o: c.set_environment_pose(o._T_world_grid)
    )
    real_valid = CollisionChecker.is_valid

    def whole_scene(c, q):
        c.contact_first, c._contact = False, -1
        return real_valid(c, q)

    def spent(b):
        if b.hit is None:
            if b.cpu_s() >= b.budget_s:
                b.hit = "cpu"
            elif b.wall_s() >= b.wall_cap_s:
                b.hit = "wall"
        return b.hit is not None

    monkeypatch.setattr(CollisionChecker, "is_valid", whole_scene)
    monkeypatch.setattr(Budget, "spent", spent)
    reference = build_feasible_set(name, body, params, workers=1)
    assert 0 < len(reference) < params.n_candidates, "a lattice with feasible and infeasible cells"
    np.testing.assert_array_equal(fast.feasible, reference.feasible)
    np.testing.assert_array_equal(fast.robust, reference.robust)
