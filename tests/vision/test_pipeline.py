"""The per-frame pipeline: validation gate, world frame, body parts, stops, watchdog."""

from __future__ import annotations

import math

import numpy as np
import pytest

from app.body.person import ArmPose
from app.vision.camera import load_camera
from app.vision.pipeline import VisionPipeline, VisionSettings
from tests.support.frames import wire_frame

CAMERA = load_camera()


@pytest.fixture(scope="module")
def _frame(person_joints):
    def _frame(t, x=1.6, **arms):
        return wire_frame(CAMERA.to_camera_points(person_joints(x, **arms)), t)

    return _frame


def test_a_camera_frame_comes_out_in_world_with_body_parts(person_joints, _frame):
    p = VisionPipeline(CAMERA)
    upd = p.process(_frame(0.0, 1.6))
    assert upd.rejected is None and upd.frame.frame == "world"
    assert np.allclose(upd.frame.joints, person_joints(1.6))
    assert upd.body.t == 0.0 and abs(upd.body.user_yaw) < 1e-9
    assert upd.body["torso"].position[0] == pytest.approx(1.6)
    assert p.frame is upd.frame and p.body is upd.body


def test_rejected_frames_are_counted_and_reach_nothing_downstream(_frame):
    p = VisionPipeline(CAMERA, VisionSettings(gamma_s=0.3))
    for k in range(300):  # the noise floor is measured over the first 8 s
        p.process(_frame(k / 30))
    assert p.is_stopped()
    body = p.body
    bad = _frame(10.0)
    bad["joints"]["left_hand"] = [float("nan")] * 3
    upd = p.process(bad)
    assert upd.rejected == "non_finite" and upd.body is None and upd.frame is None and upd.transitions == ()
    upd = p.process("garbage")
    assert upd.rejected == "not_json" and "JSON" in upd.detail
    assert p.body is body and p.is_stopped()  # the stop state did not see them
    assert p.rejected == {"non_finite": 1, "not_json": 1} and p.accepted == 300


def test_stop_transitions_come_through_the_pipeline(_frame):
    # the paper's rule on raw joints (no filter, fixed epsilon): stopped after gamma + confirm
    p = VisionPipeline(CAMERA, VisionSettings(gamma_s=0.5, confirm_s=0.1, filter_alpha=None, stillness=None))
    seen = []
    for k in range(60):
        arm = ArmPose(flexion=min(max(k - 30, 0), 10) * 0.12)  # raises the right arm from frame 30
        upd = p.process(_frame(k / 30, right_arm=arm))
        seen += [(tr.part, tr.state, round(tr.t * 30)) for tr in upd.transitions]
    assert ("user", "stopped", 19) in seen
    assert any(part == "right_arm" and state == "moving" and 30 <= k <= 33 for part, state, k in seen)
    assert not any(part == "torso" and state == "moving" for part, state, _ in seen)


def test_the_watchdog_follows_t_received_or_the_frame_time(_frame):
    p = VisionPipeline(CAMERA)
    p.process(_frame(5.0), t_received=100.0)
    assert p.tick(100.05) == [] and p.tick(100.2) == ["tracker_lost"]
    upd = p.process(_frame(5.2), t_received=100.3)
    assert upd.tracker_events == ("tracker_back",)
    q = VisionPipeline(CAMERA)
    q.process(_frame(1.0))
    assert q.tick(1.2) == ["tracker_lost"]
    assert q.process("not a frame").tracker_events == ()  # bad frames do not bring it back
    assert q.process(_frame(1.3)).tracker_events == ("tracker_back",)


def test_settings_reach_the_stop_detector():
    s = VisionSettings(gamma_s=0.8, epsilon_m=0.03, epsilon_rad=math.radians(5))
    d = VisionPipeline(CAMERA, s).stop
    assert (d.gamma_s, d.epsilon_m, d.epsilon_rad) == (0.8, 0.03, math.radians(5))
