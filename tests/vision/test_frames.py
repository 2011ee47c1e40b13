"""The skeleton frame format: parsing, unit detection, and every rejection reason."""

from __future__ import annotations

import json

import numpy as np
import pytest

from app.errors import InvalidInputError
from app.skeleton import JOINT_INDEX, JOINT_NAMES, SkeletonFrame
from app.vision.camera import load_camera
from app.vision.frames import REASONS, FrameRejected, FrameValidator, checked_frame, frame_to_json
from app.vision.joint_sets import AZURE_KINECT_JOINTS, KINECT2_JOINTS
from tests.support.frames import wire_frame

CAMERA = load_camera()


@pytest.fixture
def cam_joints(person_joints) -> np.ndarray:
    """A person 2 m in front of Baxter, in the head Kinect's camera space [m]."""
    return CAMERA.to_camera_points(person_joints(2.0))


def _reason(validator: FrameValidator, obj) -> str:
    with pytest.raises(FrameRejected) as e:
        validator.validate(obj)
    assert e.value.detail and e.value.reason in str(e.value)
    return e.value.reason


def test_a_good_frame_becomes_a_skeleton_frame(cam_joints):
    v = FrameValidator()
    conf = {n: 0.5 for n in JOINT_NAMES[:3]}
    f = v.validate(wire_frame(cam_joints, 1.5, confidence=conf, t_received=99.0))
    assert f.t == 1.5 and f.frame == "camera"
    assert np.allclose(f.joints, cam_joints)
    assert f.confidence[:3].tolist() == [0.5] * 3 and f.confidence[3:].min() == 1.0
    assert v.accepted == 1 and v.rejected == {}


def test_json_text_and_bytes_are_accepted(cam_joints):
    v = FrameValidator()
    v.validate(json.dumps(wire_frame(cam_joints, 0.0)))
    v.validate(json.dumps(wire_frame(cam_joints, 0.1)).encode())
    assert v.accepted == 2


def test_millimetres_declared_or_detected_become_metres(cam_joints):
    v = FrameValidator()
    f = v.validate(wire_frame(cam_joints * 1000, 0.0, units="mm"))
    assert np.allclose(f.joints, cam_joints)
    undeclared = FrameValidator()
    f = undeclared.validate(wire_frame(cam_joints * 1000, 0.0, units=None))
    assert np.allclose(f.joints, cam_joints) and undeclared.detected_units == "mm"
    # the stream was detected as millimetres: an undeclared frame in metres is refused
    assert _reason(undeclared, wire_frame(cam_joints, 0.1, units=None)) == "bad_units"


@pytest.mark.parametrize(
    "reason, make",
    [
        ("not_json", lambda j: "{not json"),
        ("not_json", lambda j: b"\xff\xfe\x00"),
        ("bad_field", lambda j: [1, 2, 3]),
        ("bad_field", lambda j: {**wire_frame(j, 0.0), "t": "soon"}),
        ("bad_field", lambda j: {k: v for k, v in wire_frame(j, 0.0).items() if k != "t"}),
        ("bad_field", lambda j: {**wire_frame(j, 0.0), "frame": "robot"}),
        ("bad_field", lambda j: {**wire_frame(j, 0.0), "joints": [[0, 0, 0]] * 15}),
        (
            "bad_field",
            lambda j: {**wire_frame(j, 0.0), "joints": {**wire_frame(j, 0.0)["joints"], "spine": [0, 0, 2]}},
        ),
        (
            "bad_field",
            lambda j: {**wire_frame(j, 0.0), "joints": {**wire_frame(j, 0.0)["joints"], "head": [0, 2]}},
        ),
        (
            "bad_field",
            lambda j: {**wire_frame(j, 0.0), "joints": {**wire_frame(j, 0.0)["joints"], "head": ["a", 0, 2]}},
        ),
        ("bad_field", lambda j: wire_frame(j, 0.0, confidence={"head": 1.5})),
        ("bad_field", lambda j: wire_frame(j, 0.0, confidence=[1.0])),
        ("bad_field", lambda j: wire_frame(j, 0.0, joint_set="kinect7")),
        ("non_finite", lambda j: wire_frame(j, float("nan"))),
        ("non_finite", lambda j: wire_frame(np.where(np.arange(45).reshape(15, 3) == 7, np.inf, j), 0.0)),
        (
            "non_finite",
            lambda j: json.dumps(wire_frame(np.where(np.arange(45).reshape(15, 3) == 0, np.nan, j), 0.0)),
        ),
        ("non_finite", lambda j: wire_frame(j, 0.0, confidence={"head": float("nan")})),
        (
            "missing_joint",
            lambda j: {**wire_frame(j, 0.0), "joints": dict(list(wire_frame(j, 0.0)["joints"].items())[1:])},
        ),
        (
            "missing_joint",
            lambda j: {**wire_frame(j, 0.0), "joints": {**wire_frame(j, 0.0)["joints"], "left_hand": None}},
        ),
        ("bad_units", lambda j: wire_frame(j, 0.0, units="cm")),
        ("bad_units", lambda j: wire_frame(j * 1000, 0.0, units="m")),
        ("bad_units", lambda j: wire_frame(j, 0.0, units="mm")),
        ("out_of_range", lambda j: wire_frame(j + [0.0, 0.0, 5.0], 0.0)),  # 7 m away
        ("out_of_range", lambda j: wire_frame(j - [0.0, 0.0, 1.8], 0.0)),  # inside the sensor's blind zone
        (
            "out_of_range",
            lambda j: wire_frame(j + [0.0, 0.0, 1.0], 0.0, frame="world"),
        ),  # 3 m above the floor
        (
            "implausible_bone",
            lambda j: wire_frame(np.where(np.arange(15)[:, None] == 5, j + [0, 1.5, 0], j), 0.0),
        ),
        ("implausible_bone", lambda j: wire_frame(np.where(np.arange(15)[:, None] == 4, j[3], j), 0.0)),
    ],
)
def test_every_bad_frame_is_rejected_with_its_reason_and_counted(cam_joints, reason, make):
    v = FrameValidator()
    assert _reason(v, make(cam_joints)) == reason
    assert v.rejected == {reason: 1} and v.accepted == 0


def test_time_must_increase(cam_joints):
    v = FrameValidator()
    v.validate(wire_frame(cam_joints, 1.0))
    assert _reason(v, wire_frame(cam_joints, 1.0)) == "time_not_increasing"
    assert _reason(v, wire_frame(cam_joints, 0.5)) == "time_not_increasing"
    v.validate(wire_frame(cam_joints, 1.1))  # rejected frames did not move the clock
    assert v.rejected == {"time_not_increasing": 2} and v.accepted == 2 and v.last_t == 1.1


def test_all_reasons_are_documented_and_unknown_ones_are_a_bug():
    import app.vision.frames as frames

    for reason in REASONS:
        assert f"``{reason}``" in frames.__doc__
    with pytest.raises(AssertionError):
        FrameRejected("sunspots", "?")


def test_skeleton_frames_are_validated_too(cam_joints):
    v = FrameValidator()
    assert v.validate(SkeletonFrame(0.0, cam_joints, "camera")).t == 0.0
    assert _reason(v, SkeletonFrame(0.0, cam_joints, "camera")) == "time_not_increasing"
    far = SkeletonFrame(1.0, cam_joints + [0, 0, 9.0], "camera")
    assert _reason(v, far) == "out_of_range"


def test_kinect2_and_azure_kinect_named_joints_are_mapped(cam_joints):
    k2 = np.zeros((25, 3))
    idx = {n: i for i, n in enumerate(KINECT2_JOINTS)}
    pick = {"head": "Head", "neck": "SpineShoulder", "torso": "SpineMid", "left_hand": "HandLeft"}
    for name in JOINT_NAMES:
        sdk = pick.get(name) or name.split("_")[1].capitalize() + name.split("_")[0].capitalize()
        sdk = sdk.replace("Foot", "Ankle")
        k2[idx[sdk]] = cam_joints[JOINT_INDEX[name]]
    obj = {
        "t": 0.0,
        "frame": "camera",
        "joint_set": "kinect2",
        "joints": {n: k2[i].tolist() for n, i in idx.items()},
    }
    f = FrameValidator().validate(obj)
    assert np.allclose(f.joints, cam_joints)
    # Azure Kinect: millimetres, x right and y down
    az = {n: [0.0, 0.0, 2000.0] for n in AZURE_KINECT_JOINTS}
    for name in JOINT_NAMES:
        side, part = (name.split("_") + [""])[:2] if "_" in name else ("", name)
        key = {"head": "HEAD", "neck": "NECK"}.get(name) or f"{part.upper()}_{side.upper()}"
        key = key.replace("FOOT", "ANKLE")
        if name == "torso":
            continue
        x, y, z = cam_joints[JOINT_INDEX[name]] * 1000
        az[key] = [-x, -y, z]
    x, y, z = cam_joints[JOINT_INDEX["torso"]] * 1000
    az["SPINE_NAVEL"], az["SPINE_CHEST"] = [-x, -y - 50, z], [-x, -y + 50, z]
    f = FrameValidator().validate({"t": 0.0, "units": "mm", "joint_set": "azure_kinect", "joints": az})
    assert np.allclose(f.joints, cam_joints, atol=1e-9)


def test_frame_to_json_round_trips(cam_joints):
    f = SkeletonFrame(2.0, cam_joints, "camera", np.linspace(0, 1, 15))
    back = FrameValidator().validate(json.loads(json.dumps(frame_to_json(f))))
    assert np.allclose(back.joints, f.joints) and np.allclose(back.confidence, f.confidence)


def test_checked_frames_are_read_only(cam_joints):
    f = checked_frame(0.0, cam_joints.copy(), "camera", np.ones(15))
    with pytest.raises(ValueError):
        f.joints[0, 0] = 1.0
    assert isinstance(FrameRejected("bad_field", "x"), InvalidInputError)


def test_a_cameras_range_checks_measured_joints_and_lets_inferred_ones_be(cam_joints):
    """Kinect v2 reports inferred joints (its guess) anywhere, even behind the sensor."""
    from app.vision.camera import load_camera
    from app.vision.frames import FrameRejected, FrameValidator, TrackerRange

    v2 = TrackerRange.for_camera(load_camera("models/camera/kinect_v2.toml"))
    assert v2.camera_depth == pytest.approx((0.4, 4.6)) and v2.measured_only
    near = cam_joints - cam_joints[:, 2:3] * [0, 0, 1] + [0.0, 0.0, 0.6]  # every joint 0.6 m away
    conf = np.ones(len(near))
    foot = near.copy()
    foot[-1, 2] = -0.1  # the inferred right foot, behind the sensor plane
    conf_inferred = conf.copy()
    conf_inferred[-1] = 0.5
    ok = SkeletonFrame(0.0, foot, "camera", conf_inferred)
    assert FrameValidator(v2).validate(ok).t == 0.0
    with pytest.raises(FrameRejected) as e:  # measured, it is out of range
        FrameValidator(v2).validate(SkeletonFrame(0.0, foot, "camera", conf))
    assert e.value.reason == "out_of_range" and "right_foot" in e.value.detail
    v1 = TrackerRange.for_camera(load_camera())  # the head Kinect v1 sees from 0.8 m only
    with pytest.raises(FrameRejected):
        FrameValidator(v1).validate(SkeletonFrame(0.0, near, "camera", conf))
