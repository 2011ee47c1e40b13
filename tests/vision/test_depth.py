"""The depth-image path: render as a Kinect v1 sees the person, clean, back-project, voxelise."""

from __future__ import annotations

import numpy as np
import pytest

from app.body.capsules import capsule_body, skeleton_grid
from app.body.person import ArmPose, PersonModel, Placement, wheelchair
from app.errors import InvalidInputError
from app.skeleton import JOINT_INDEX
from app.vision.camera import load_camera
from app.vision.depth import DepthNoise, clean_depth, depth_grid, depth_points, render_depth, unique_voxels

CAMERA = load_camera()
RES = 0.02


@pytest.fixture(scope="module")
def scene(person_joints):
    joints = person_joints(2.0, 0.1, 0.2, right_arm=ArmPose(flexion=1.2, elbow=0.5))
    body = capsule_body(joints, margin=0.0)
    return joints, body, render_depth(CAMERA, body, noise=DepthNoise(), seed=1)


def _keys(points):
    return set(map(tuple, np.rint(points / RES).astype(int)))


def test_rendered_depth_is_a_kinect_v1_image_of_the_person(scene):
    joints, body, img = scene
    assert img.shape == (480, 640) and img.dtype == np.uint16
    clean = render_depth(CAMERA, body)
    u, v = np.rint(CAMERA.project(joints[JOINT_INDEX["torso"]][None], frame="world")[0]).astype(int)
    torso_z = CAMERA.to_camera_points(joints[JOINT_INDEX["torso"]][None])[0, 2]
    # the torso pixel sees the body's front surface, a little nearer than the torso joint
    assert 0.05 < torso_z - clean[v, u] / 1000 < 0.25
    assert clean[5, 5] == 0  # no background
    assert 20_000 < (clean > 0).sum() < 80_000
    hand = CAMERA.project(joints[JOINT_INDEX["right_hand"]][None], frame="world")[0]
    assert clean[int(hand[1]), int(hand[0])] < clean[v, u]  # the raised hand is nearer than the chest


def test_cleaning_removes_speckles_and_fills_pinholes(scene):
    _, body, noisy = scene
    truth = render_depth(CAMERA, body) > 0
    cleaned = clean_depth(noisy) > 0
    assert (noisy > 0)[~truth].sum() > 300  # speckles in the background before
    assert cleaned[~truth].sum() < 30  # a few left only where they touch the person
    assert (cleaned != truth).mean() < 0.005


def test_depth_grid_agrees_with_the_skeleton_grid(scene):
    joints, body, img = scene
    grid = depth_grid(CAMERA, img, RES)
    assert grid.frame == "world" and grid.resolution == RES and len(grid) > 1000
    assert np.allclose(grid.points / RES, np.rint(grid.points / RES))  # the same lattice as the skeleton grid
    # what the camera sees lies on the capsule body's surface, within 2 voxels
    d = np.abs(body.distance(grid.points))
    assert np.mean(d <= 2 * RES) > 0.98
    # ... and inside the skeleton grid with its 5 cm safety margin
    inflated = _keys(skeleton_grid(joints, RES, margin=0.05).points)
    assert np.mean([k in inflated for k in _keys(grid.points)]) > 0.98
    # ... and it covers the skeleton grid's visible surface: the voxels whose centre lies within
    # 2 voxels of the noise-free rendered depth along their pixel's ray
    solid = skeleton_grid(joints, RES, margin=0.0).points
    uv = np.rint(CAMERA.project(solid, frame="world")).astype(int)
    inside = (uv[:, 0] >= 0) & (uv[:, 0] < 640) & (uv[:, 1] >= 0) & (uv[:, 1] < 480)
    surface = render_depth(CAMERA, body)[uv[inside, 1], uv[inside, 0]] / 1000.0
    depth_of_voxel = CAMERA.to_camera_points(solid[inside])[:, 2]
    visible = solid[inside][np.abs(depth_of_voxel - surface) <= 2 * RES]
    seen = _keys(grid.points)
    steps = [(a, b, c) for a in (-1, 0, 1) for b in (-1, 0, 1) for c in (-1, 0, 1)]
    near = [any((k[0] + a, k[1] + b, k[2] + c) in seen for a, b, c in steps) for k in _keys(visible)]
    assert len(visible) > 1000 and np.mean(near) > 0.9


def test_wheelchair_boxes_are_seen_too():
    place = Placement(1.8, 0.0, 0.0)
    j = PersonModel(1.7, seated=True).skeleton(place)
    body = capsule_body(j, margin=0.0)
    alone = render_depth(CAMERA, body)
    with_chair = render_depth(CAMERA, body, wheelchair().boxes, place)
    assert (with_chair > 0).sum() > (alone > 0).sum() + 2000
    assert np.all(with_chair[alone > 0] <= alone[alone > 0])  # the chair never draws behind the person
    grid = depth_grid(CAMERA, with_chair)
    assert grid.points[:, 2].min() < 0.3  # the wheels, below the seat (the floor there is out of view)


def test_depth_points_back_project_exactly():
    img = np.zeros((480, 640), np.uint16)
    img[239, 319] = 2000  # the pixel nearest the optical axis, 2 m
    pts = depth_points(CAMERA, img, stride=1)
    expected = CAMERA.to_world_points(
        np.array([[-(319 - CAMERA.cx) / CAMERA.fx * 2, -(239 - CAMERA.cy) / CAMERA.fy * 2, 2.0]])
    )
    assert np.allclose(pts, expected)
    assert depth_grid(CAMERA, np.zeros((480, 640), np.uint16)).is_empty


def test_unique_voxels_has_one_entry_per_cell_whatever_the_spread():
    pts = np.array([[0.0, 0.0, 0.0], [0.004, 0.0, 0.0], [0.02, 0.0, 0.0], [100.0, 0.0, 0.0]])
    assert unique_voxels(pts, 0.02).tolist() == [[0, 0, 0], [1, 0, 0], [5000, 0, 0]]


def test_bad_images_are_refused():
    with pytest.raises(InvalidInputError):
        depth_grid(CAMERA, np.zeros((480, 640), np.float32))
    with pytest.raises(InvalidInputError):
        depth_points(CAMERA, np.zeros((240, 320), np.uint16))
    with pytest.raises(InvalidInputError):
        depth_grid(CAMERA, np.zeros((480, 640), np.uint16), resolution=0.0)
