"""The capsule body of a skeleton and its occupancy grid."""

from __future__ import annotations

import numpy as np
import pytest

from app.body.capsules import (
    CAPSULE_NAMES,
    CapsuleBody,
    capsule_body,
    estimate_height,
    skeleton_grid,
    voxelize,
)
from app.body.person import ArmPose, PersonModel, Placement, wheelchair
from app.errors import InvalidInputError
from app.skeleton import JOINT_INDEX

RES = 0.02


def _keys(points: np.ndarray, res: float = RES) -> set[tuple[int, int, int]]:
    return set(map(tuple, np.round(points / res).astype(int)))


def _brute_force(body: CapsuleBody, res: float = RES) -> set[tuple[int, int, int]]:
    """Every lattice point of the bounding box tested by its distance to the capsules."""
    lo = np.floor((np.minimum(body.p0, body.p1) - body.radius[:, None]).min(0) / res) - 1
    hi = np.ceil((np.maximum(body.p0, body.p1) + body.radius[:, None]).max(0) / res) + 1
    axes = [np.arange(lo[i], hi[i] + 1) * res for i in range(3)]
    pts = np.stack(np.meshgrid(*axes, indexing="ij"), -1).reshape(-1, 3)
    inside = np.concatenate([body.distance(c) <= 1e-9 for c in np.array_split(pts, 40)])
    return _keys(pts[inside], res)


@pytest.fixture(scope="module")
def standing() -> np.ndarray:
    arm = ArmPose(flexion=1.2, abduction=0.3, elbow=0.8)
    return PersonModel(1.75).skeleton(Placement(1.0, 0.1, 0.3), right_arm=arm)


def test_grid_is_exactly_the_voxel_centres_inside_the_capsules(standing):
    body = capsule_body(standing)
    grid = voxelize(body)
    assert len(grid) == len(_keys(grid.points)), "no duplicate voxels"
    assert _keys(grid.points) == _brute_force(body)


def test_random_capsules_including_vertical_horizontal_and_spheres_match_brute_force():
    rng = np.random.default_rng(3)
    for _ in range(12):
        p0 = rng.uniform(-0.3, 0.3, (4, 3))
        p1 = p0 + rng.uniform(-0.3, 0.3, (4, 3))
        p1[0] = p0[0] + [0.0, 0.0, 0.25]  # vertical
        p1[1] = p0[1] + [0.2, -0.1, 0.0]  # horizontal
        p1[2] = p0[2]  # sphere
        body = CapsuleBody(p0, p1, rng.uniform(0.03, 0.12, 4), names=("a", "b", "c", "d"))
        assert _keys(voxelize(body).points) == _brute_force(body)


def test_voxel_centres_lie_on_the_resolution_lattice(standing):
    grid = skeleton_grid(standing, resolution=0.03)
    assert grid.resolution == 0.03
    assert np.allclose(grid.points / 0.03, np.round(grid.points / 0.03))


def test_every_joint_is_covered_and_the_grid_spans_the_body(standing):
    grid = skeleton_grid(standing, margin=0.0)
    for name, i in JOINT_INDEX.items():
        d = np.linalg.norm(grid.points - standing[i], axis=1).min()
        assert d <= RES, name
    top = standing[JOINT_INDEX["head"], 2] + 0.052 * 1.75
    assert grid.points[:, 2].max() == pytest.approx(top, abs=RES)
    assert grid.points[:, 2].min() < 0.05  # the feet reach the floor


def test_the_safety_margin_grows_every_capsule(standing):
    tight = capsule_body(standing, margin=0.0)
    loose = capsule_body(standing, margin=0.05)
    assert np.allclose(loose.radius - tight.radius, 0.05)
    small, big = voxelize(tight), voxelize(loose)
    assert _keys(small.points) < _keys(big.points)
    # a point 4 cm off the bare body surface is inside the inflated one
    hand = standing[JOINT_INDEX["right_hand"]]
    probe = hand + np.array([0.0, 0.0, tight.radius[CAPSULE_NAMES.index("right_hand")] + 0.04])
    assert tight.distance(probe[None])[0] > 0 > loose.distance(probe[None])[0]


def test_head_is_a_sphere_with_the_documented_radius(standing):
    body = capsule_body(standing, margin=0.0)
    k = CAPSULE_NAMES.index("head")
    assert np.array_equal(body.p0[k], body.p1[k])
    assert body.radius[k] == pytest.approx(0.052 * 1.75)


@pytest.mark.parametrize("height", [1.5, 1.75, 1.95])
def test_body_height_is_estimated_from_the_bones(height):
    j = PersonModel(height).skeleton(Placement(1.2, 0.0, 0.0))
    assert estimate_height(j) == pytest.approx(height, rel=0.01)
    seated = PersonModel(height, seated=True).skeleton(Placement(1.2, 0.0, 0.0))
    assert estimate_height(seated) == pytest.approx(height, rel=0.05)


def test_one_wild_joint_does_not_change_the_estimated_height():
    j = PersonModel(1.7).skeleton(Placement(1.0, 0.0, 0.0)).copy()
    j[JOINT_INDEX["left_knee"]] += [0.0, 0.0, 0.3]
    assert estimate_height(j) == pytest.approx(1.7, rel=0.03)


def test_wheelchair_boxes_are_placed_with_the_person():
    place = Placement(1.1, -0.2, np.pi / 2)
    j = PersonModel(1.7, seated=True).skeleton(place)
    chair = wheelchair().boxes
    grid = skeleton_grid(j, boxes=chair, box_frame=place, margin=0.0)
    keys = _keys(grid.points)
    # the right wheel sits at person (0.05, 0.30, 0.32): rotated by +90 deg -> world (-0.30, 0.05)
    wheel = place.to_world(np.array([[0.05, 0.30, 0.32]]))[0]
    assert wheel[0] == pytest.approx(1.1 - 0.30) and wheel[1] == pytest.approx(-0.2 + 0.05)
    assert tuple(np.round(wheel / RES).astype(int)) in keys
    assert len(grid) > len(skeleton_grid(j, margin=0.0))


def test_boxes_in_world_without_a_frame_fill_exactly_their_extent():
    grid = voxelize(None, boxes=[((0.5, 0.0, 0.5), (0.1, 0.05, 0.02))])
    assert len(grid) == 11 * 5 * 3  # x 0.40..0.60, y -0.04..0.04, z 0.48..0.52
    assert grid.points.min(0) == pytest.approx([0.4, -0.04, 0.48])
    assert grid.points.max(0) == pytest.approx([0.6, 0.04, 0.52])


def test_shell_keeps_only_the_surface_of_the_solid(standing):
    body = capsule_body(standing)
    solid, shell = _keys(voxelize(body).points), _keys(voxelize(body, shell=True).points)
    assert shell < solid and len(shell) < len(solid) / 2
    steps = [(1, 0, 0), (-1, 0, 0), (0, 1, 0), (0, -1, 0), (0, 0, 1), (0, 0, -1)]
    for v in list(solid - shell)[:500]:
        assert all((v[0] + a, v[1] + b, v[2] + c) in solid for a, b, c in steps)
    for v in list(shell)[:500]:
        assert any((v[0] + a, v[1] + b, v[2] + c) not in solid for a, b, c in steps)


def test_empty_inputs_give_an_empty_grid():
    assert voxelize(None).is_empty


@pytest.mark.parametrize(
    "call",
    [
        lambda j: capsule_body(j[:14]),
        lambda j: capsule_body(np.where(np.arange(45).reshape(15, 3) == 4, np.nan, j)),
        lambda j: capsule_body(j, margin=-0.01),
        lambda j: skeleton_grid(j, resolution=0.0),
        lambda j: skeleton_grid(j, boxes=[((0, 0, 0), (0.1, -0.1, 0.1))]),
        lambda j: CapsuleBody(j[:2], j[1:3], np.array([0.1, 0.0]), names=("a", "b")),
        lambda j: CapsuleBody(j[:2], j[1:3], np.array([0.1]), names=("a",)),
    ],
)
def test_bad_input_is_refused_with_a_reason(standing, call):
    with pytest.raises(InvalidInputError):
        call(standing)
