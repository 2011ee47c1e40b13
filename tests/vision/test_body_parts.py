"""Body parts (head, torso, arms) and the user's yaw from skeleton joints."""

from __future__ import annotations

import math

import numpy as np
import pytest

from app.body.person import ArmPose
from app.geometry import quat_angle
from app.skeleton import JOINT_INDEX, SkeletonFrame
from app.vision.body_parts import body_state
from app.vision.camera import load_camera
from app.vision.frames import FrameRejected, FrameValidator
from app.vision.sources import kinect2_csv_frames
from tests.support.frames import RECORDINGS

IDENTITY = np.array([0.0, 0.0, 0.0, 1.0])


def _state(joints, t=0.0, conf=None, previous=None):
    c = np.ones(15) if conf is None else conf
    return body_state(SkeletonFrame(t, joints, "world", c), previous)


def test_a_person_facing_the_robot_has_every_part_aligned_with_world(person_joints):
    s = _state(person_joints(1.5, 0.2))
    assert s.user_yaw == pytest.approx(0.0, abs=1e-9)
    assert quat_angle(s["torso"].quat, IDENTITY) < 1e-9
    assert quat_angle(s["head"].quat, IDENTITY) < 1e-9
    for arm in ("left_arm", "right_arm"):  # hanging, slightly abducted (0.12 rad)
        assert quat_angle(s[arm].quat, IDENTITY) < 0.15
        assert abs(s[arm].yaw) < 1e-6


@pytest.mark.parametrize("yaw", [-2.5, -0.6, 0.3, 1.2, 3.0])
def test_turning_left_is_positive_yaw_for_the_user_and_every_part(yaw, person_joints):
    s = _state(person_joints(1.5, 0.0, yaw))
    assert s.user_yaw == pytest.approx(yaw, abs=1e-9)
    for part in ("head", "torso", "left_arm", "right_arm"):
        assert s[part].yaw == pytest.approx(yaw, abs=1e-6), part


def test_positions_come_from_the_joints(person_joints):
    j = person_joints(1.5, -0.1)
    s = _state(j)
    assert np.allclose(s["torso"].position, j[JOINT_INDEX["torso"]])
    assert np.allclose(s["head"].position, j[JOINT_INDEX["head"]])
    arm = s["left_arm"].position
    shoulder, hand = j[JOINT_INDEX["left_shoulder"]], j[JOINT_INDEX["left_hand"]]
    assert np.linalg.norm(arm - shoulder) < np.linalg.norm(arm - hand)  # centre of mass near the elbow
    assert arm[1] < s["torso"].position[1] < s["right_arm"].position[1]  # the user's left is world -y


def test_an_arm_raised_forwards_turns_its_frame_and_moves_its_position_towards_the_robot(person_joints):
    hanging = _state(person_joints(1.5))
    raised = _state(person_joints(1.5, right_arm=ArmPose(flexion=math.pi / 2, abduction=0.0, elbow=0.0)))
    R = raised["right_arm"].pose.rotation
    assert np.allclose(R[:, 2], [1.0, 0.0, 0.0], atol=1e-6)  # the arm's z: opposite to the upper arm (-x)
    assert quat_angle(raised["right_arm"].quat, IDENTITY) == pytest.approx(math.pi / 2, abs=1e-6)
    assert raised["right_arm"].position[0] < hanging["right_arm"].position[0] - 0.2
    assert raised["right_arm"].position[2] > hanging["right_arm"].position[2] + 0.2
    assert quat_angle(raised["torso"].quat, hanging["torso"].quat) < 1e-9  # the torso did not move


def test_the_head_tilts_with_the_neck_to_head_line(person_joints):
    j = person_joints(1.5).copy()
    neck = j[JOINT_INDEX["neck"]]
    j[JOINT_INDEX["head"]] = neck + 0.16 * np.array(
        [-np.sin(0.3), 0.0, np.cos(0.3)]
    )  # nods towards the robot
    s = _state(j)
    assert quat_angle(s["head"].quat, s["torso"].quat) == pytest.approx(0.3, abs=1e-6)
    assert s["head"].yaw == pytest.approx(0.0, abs=1e-6)


def test_untrusted_joints_hold_the_previous_part_pose(person_joints):
    j = person_joints(1.5)
    before = _state(j)
    moved = j.copy()
    moved[JOINT_INDEX["right_hand"]] += [0.0, 0.3, 0.4]  # a wild, untracked hand
    conf = np.ones(15)
    conf[JOINT_INDEX["right_hand"]] = 0.0
    after = _state(moved, 0.1, conf, before)
    assert after["right_arm"] is before["right_arm"]
    assert after["left_arm"] is not before["left_arm"]
    alone = _state(moved, 0.1, conf)  # without a previous state: computed as it is
    assert not np.allclose(alone["right_arm"].position, before["right_arm"].position)


def test_an_untrusted_torso_joint_uses_neck_and_hips_and_untrusted_shoulders_use_the_hips(person_joints):
    j = person_joints(1.5, 0.0, 0.4)
    before = _state(j)
    bad = j.copy()
    bad[JOINT_INDEX["torso"]] += [0.5, 0.0, 0.0]
    bad[JOINT_INDEX["left_shoulder"]] += [0.0, 0.0, 0.3]
    conf = np.ones(15)
    conf[[JOINT_INDEX["torso"], JOINT_INDEX["left_shoulder"]]] = 0.0
    s = _state(bad, 0.1, conf, before)
    pelvis = 0.5 * (j[JOINT_INDEX["left_hip"]] + j[JOINT_INDEX["right_hip"]])
    assert np.allclose(s["torso"].position, 0.5 * (j[JOINT_INDEX["neck"]] + pelvis))
    assert s.user_yaw == pytest.approx(0.4, abs=1e-9)
    assert s["left_arm"] is before["left_arm"]


def test_quaternions_are_unit_and_read_only(person_joints):
    s = _state(person_joints(1.5, 0.0, 1.0))
    for part in s.parts.values():
        assert np.linalg.norm(part.quat) == pytest.approx(1.0)
        with pytest.raises(ValueError):
            part.pose.position[0] = 0.0


@pytest.mark.parametrize("name", RECORDINGS)
def test_real_kinect2_people_face_the_camera_upright(name, kinect2_recording):
    camera, validator, prev = load_camera(), FrameValidator(), None
    yaws, n = [], 0
    for raw in kinect2_csv_frames(kinect2_recording(name)):
        try:
            frame = camera.to_world(validator.validate(raw))
        except FrameRejected:
            continue
        s = body_state(frame, prev)
        prev, n = s, n + 1
        yaws.append(s.user_yaw)
        assert s["head"].position[2] > s["torso"].position[2]
        for part in s.parts.values():
            assert np.all(np.isfinite(part.pose.as_list()))
    assert n > 100
    # People face the sensor (Baxter's camera looks along +x: facing it is yaw 0), except in
    # Ges04 where the right shoulder is ~23 cm farther from the sensor than the left: turned right.
    expected = -35.0 if name == "Ges04_comehere" else 0.0
    assert math.degrees(float(np.median(yaws))) == pytest.approx(expected, abs=20.0)
