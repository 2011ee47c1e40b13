"""The tracker's camera: T_world_camera from models/camera, conversions, projection."""

from __future__ import annotations

import numpy as np
import pytest

from app.errors import ConfigError, InvalidInputError
from app.geometry import Pose
from app.skeleton import JOINT_INDEX, SkeletonFrame
from app.vision.camera import CameraModel, camera_rotation, load_camera


def test_default_camera_is_a_kinect_on_baxters_head_looking_at_the_user():
    cam = load_camera()
    p = cam.T_world_camera.position
    assert p[2] == pytest.approx(1.80) and abs(p[1]) < 1e-9 and 0.0 < p[0] < 0.3
    optical_axis = cam.T_world_camera.rotation[:, 2]
    assert optical_axis[0] > 0.9  # towards the user (+x)
    assert np.degrees(np.arcsin(-optical_axis[2])) == pytest.approx(18.0)
    assert (cam.width, cam.height) == (640, 480) and 520 <= cam.fx <= 600


def test_camera_axes_follow_the_kinect_convention():
    R = camera_rotation(0.0)
    assert np.allclose(R[:, 0], [0, 1, 0])  # x: the sensor's left = world +y when looking along +x
    assert np.allclose(R[:, 1], [0, 0, 1])  # y: up
    assert np.allclose(R[:, 2], [1, 0, 0])  # z: away from the sensor
    assert np.linalg.det(camera_rotation(18.0, 30.0)) == pytest.approx(1.0)


def test_to_world_and_to_camera_are_inverse(person_joints):
    cam = load_camera()
    world = SkeletonFrame(1.0, person_joints(2.0, 0.3, 0.5), "world")
    there = cam.to_camera(world)
    assert there.frame == "camera" and cam.to_camera(there) is there
    back = cam.to_world(there)
    assert back.frame == "world" and np.allclose(back.joints, world.joints)
    assert np.array_equal(back.confidence, world.confidence)


def test_a_person_in_front_of_baxter_is_in_view_with_their_left_on_the_image_right(person_joints):
    cam = load_camera()
    uv = cam.project(person_joints(2.5), frame="world")
    assert np.all((uv[:, 0] > 0) & (uv[:, 0] < 640))
    head, knee = uv[JOINT_INDEX["head"]], uv[JOINT_INDEX["left_knee"]]
    assert 0 < head[1] < knee[1] < 480  # head above the knees
    assert uv[JOINT_INDEX["left_shoulder"], 0] > uv[JOINT_INDEX["right_shoulder"], 0]
    centre = cam.project(np.array([[0.0, 0.0, 2.0]]))
    assert np.allclose(centre, [[cam.cx, cam.cy]])
    assert np.isnan(cam.project(np.array([[0.0, 0.0, -1.0]]))).all()  # behind the camera


def test_camera_files_are_validated(tmp_path):
    good = tmp_path / "cam.toml"
    good.write_text("[T_world_camera]\nposition = [0, 0, 1]\nquat = [0, 0, 0, 1]\n[intrinsics]\nfx = 500.0\n")
    cam = load_camera(good)
    assert cam.fx == 500.0 and cam.name == "cam"
    bad = {
        "missing.toml": None,
        "syntax.toml": "[T_world_camera\n",
        "nopose.toml": "[intrinsics]\nfx = 500.0\n",
        "field.toml": "[T_world_camera]\nposition = [0, 0, 1]\n[intrinsics]\nfocal = 500.0\n",
        "value.toml": "[T_world_camera]\nposition = [0, 0, 1]\n[intrinsics]\nfx = -1.0\n",
        "pos.toml": "[T_world_camera]\nposition = [0, 1]\n",
    }
    for name, text in bad.items():
        path = tmp_path / name
        if text is not None:
            path.write_text(text)
        with pytest.raises(ConfigError) as e:
            load_camera(path)
        assert name in str(e.value)


def test_bad_intrinsics_and_frames_are_refused():
    with pytest.raises(InvalidInputError):
        CameraModel(Pose(), width=0)
    with pytest.raises(InvalidInputError):
        CameraModel(Pose(), min_depth_m=5.0, max_depth_m=4.0)
    with pytest.raises(InvalidInputError):
        load_camera().project(np.zeros((1, 3)), frame="robot")
