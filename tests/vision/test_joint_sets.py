"""Kinect v2 and Azure Kinect joint sets mapped onto the 15 OpenNI joints."""

from __future__ import annotations

import numpy as np
import pytest

from app.errors import InvalidInputError, UnknownNameError
from app.skeleton import JOINT_INDEX
from app.vision.joint_sets import (
    AZURE_KINECT_JOINTS,
    AZURE_KINECT_TO_OPENNI,
    KINECT2_JOINTS,
    KINECT2_TO_OPENNI,
    from_azure_kinect,
    from_kinect2,
    map_joint_set,
)
from app.vision.sources import kinect2_csv_frames


def test_the_sets_have_their_sdk_sizes_and_every_source_joint_exists():
    assert len(KINECT2_JOINTS) == 25 and len(AZURE_KINECT_JOINTS) == 32
    assert set(KINECT2_TO_OPENNI) == set(JOINT_INDEX) == set(AZURE_KINECT_TO_OPENNI)
    assert all(s in KINECT2_JOINTS for src in KINECT2_TO_OPENNI.values() for s in src)
    assert all(s in AZURE_KINECT_JOINTS for src in AZURE_KINECT_TO_OPENNI.values() for s in src)


def test_kinect2_maps_neck_to_spine_shoulder_and_states_to_confidence():
    pos = np.arange(75, dtype=float).reshape(25, 3)
    states = np.full(25, 2.0)
    states[KINECT2_JOINTS.index("AnkleLeft")] = 1
    states[KINECT2_JOINTS.index("HandRight")] = 0
    j, c = from_kinect2(pos, states)
    assert np.array_equal(j[JOINT_INDEX["neck"]], pos[KINECT2_JOINTS.index("SpineShoulder")])
    assert np.array_equal(j[JOINT_INDEX["left_foot"]], pos[KINECT2_JOINTS.index("AnkleLeft")])
    assert c[JOINT_INDEX["left_foot"]] == 0.5 and c[JOINT_INDEX["right_hand"]] == 0.0
    assert c[JOINT_INDEX["head"]] == 1.0


def test_azure_torso_is_the_mean_of_navel_and_chest_with_the_lower_confidence_in_metres():
    pos = np.zeros((32, 3))
    pos[AZURE_KINECT_JOINTS.index("SPINE_NAVEL")] = [100.0, -200.0, 2000.0]
    pos[AZURE_KINECT_JOINTS.index("SPINE_CHEST")] = [100.0, -400.0, 2000.0]
    levels = np.full(32, 3.0)
    levels[AZURE_KINECT_JOINTS.index("SPINE_CHEST")] = 1.0
    j, c = from_azure_kinect(pos, levels)
    # x right / y down in mm -> Kinect x left / y up in m
    assert np.allclose(j[JOINT_INDEX["torso"]], [-0.1, 0.3, 2.0])
    assert c[JOINT_INDEX["torso"]] == pytest.approx(1 / 3)


def test_wrong_shapes_and_unknown_sets_are_refused():
    with pytest.raises(InvalidInputError):
        from_kinect2(np.zeros((15, 3)))
    with pytest.raises(InvalidInputError):
        from_kinect2(np.zeros((25, 3)), np.zeros(3))
    with pytest.raises(UnknownNameError):
        map_joint_set("leap_motion", np.zeros((25, 3)))


def test_real_kinect2_recording_maps_to_a_person_facing_the_sensor(kinect2_recording):
    frame = next(iter(kinect2_csv_frames(kinect2_recording("Ges01_wavehand"))))
    j = {k: np.array(v) for k, v in frame["joints"].items()}
    assert j["head"][1] > j["neck"][1] > j["torso"][1] > j["left_knee"][1]  # y up
    # facing the sensor, the person's right is the sensor's left (+x)
    assert j["right_shoulder"][0] > j["left_shoulder"][0]
    assert 2.0 < j["torso"][2] < 3.0
