"""Calibration: the person's share of one interaction is what the paper's Table 1 leaves for it."""

from __future__ import annotations

import numpy as np
import pytest

from app.body.person import Placement
from app.clock import SimulatedClock
from app.paths import PROJECT_ROOT
from app.requests import RepositioningRequest
from app.simuser import calibration as cal
from app.simuser.noise import joint_noise_sd
from app.simuser.profile import load_profile
from app.simuser.user import SimulatedUser
from app.vision.camera import load_camera
from app.vision.pipeline import VisionPipeline, VisionSettings
from app.vision.stillness import StillnessSettings

CAMERA = load_camera()
DATA = PROJECT_ROOT.parent / "shared" / "data" / "kinect2"


def person_side_s(name: str, seed: int) -> float:
    """Seconds from a 0.4 m 'forwards' prompt to vision seeing the person stopped again."""
    clock = SimulatedClock()
    user = SimulatedUser(load_profile(name), CAMERA, seed=seed, clock=clock, start=Placement(1.35, 0.0, 0.0))
    # the noise floor measured in 1.5 s instead of 8: the person's side, not the floor's start-up
    vision = VisionPipeline(CAMERA, VisionSettings(stillness=StillnessSettings(min_history_s=1.5)))
    stopped_at = []
    shown = None
    while clock.now() < 20.0:
        clock.advance(0.1)
        if shown is None and clock.now() >= 1.0:
            shown = clock.now()
            user.show_request(RepositioningRequest("forwards", 0.4, "torso", (), "Please come 0.4 m closer"))
        for raw in user.frames_until(clock.now()):
            upd = vision.process(raw)
            stopped_at += [tr.t for tr in upd.transitions if tr.part == "user" and tr.state == "stopped"]
    assert shown is not None and stopped_at[-1] > shown
    return stopped_at[-1] - shown


@pytest.mark.slow
def test_one_interaction_takes_the_person_what_table1_leaves_for_them():
    times = {n: [person_side_s(n, seed) for seed in range(8)] for n in ("tall", "short")}
    mean = float(np.mean(times["tall"] + times["short"]))
    assert mean == pytest.approx(cal.PERSON_SIDE_TARGET_S, abs=1.0)  # ~6.7 s of the paper's 9.7 s
    # the paper's two people responded at different speeds (bimodal C and D): so do ours
    assert np.mean(times["short"]) > np.mean(times["tall"]) + 0.8
    assert np.std(times["short"]) > np.std(times["tall"])


def test_a_wheelchair_user_takes_longer_to_reposition():
    assert np.mean([person_side_s("tall_wheelchair", s) for s in range(3)]) > np.mean(
        [person_side_s("tall", s) for s in range(3)]
    )


@pytest.mark.skipif(not DATA.exists(), reason="shared/data/kinect2 recordings not present")
def test_our_tracker_noise_is_no_smaller_than_a_real_kinect_v2s():
    """Still trunk joints of the calmest Kinect v2 recording wander less than our Kinect v1 noise."""
    rows = np.genfromtxt(DATA / "Ges02_balancinghands.csv", delimiter=",")[:, 1:101]
    spine_mid = rows.reshape(len(rows), 25, 4)[:, 1, :3]  # SpineMid
    real_sd = float(np.mean(spine_mid.std(axis=0)))
    ours = float(joint_noise_sd(cal.NOISE_SD_M, cal.LIMB_NOISE_SD_M, cal.HAND_NOISE_SD_M)[2])
    assert real_sd < ours < 3 * real_sd  # same order, Kinect v1 noisier than v2
