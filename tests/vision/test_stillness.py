"""Stillness under a noisy tracker, through the real vision pipeline with the simulated tracker's frames.

Noise levels are the trunk's per-axis sd; elbows, knees, hands and feet are
scaled alike (app.bench.stillness.noisy_profile). The latency budget is
today's: the paper's rule on raw joints at the shipped 6 mm noise halts on a
6-12 cm move within 11-13 frames (``python -m app bench stillness``).
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from app.bench.stillness import MOVE_AT_S, _frames, noisy_profile
from app.errors import InvalidInputError
from app.simuser.profile import load_profile
from app.skeleton import SkeletonFrame
from app.vision.camera import load_camera
from app.vision.pipeline import VisionPipeline, VisionSettings
from app.vision.smoothing import JointFilter, onset_lag_frames
from app.vision.stillness import ARM_RAISE, StillnessSettings

CAMERA = load_camera()
BUDGET_FRAMES = 12  # [frames at 30 Hz] today's halt latency on a move of a few cm (module docstring)
PAPER_RAW = VisionSettings(filter_alpha=None, stillness=None)


def seated(noise_mm: float):
    return noisy_profile(load_profile("tall_wheelchair"), noise_mm / 1000)


def judge(frames, settings=None):
    """(user transitions [(t, state)], pipeline) of frames through a fresh pipeline."""
    vp = VisionPipeline(CAMERA, settings)
    out = []
    for f in frames:
        out += [(tr.t, tr.state) for tr in vp.process(f).transitions if tr.part == "user"]
    return out, vp


def latency_frames(transitions) -> float:
    before = [s for t, s in transitions if t < MOVE_AT_S]
    assert before and before[-1] == "stopped", "the person was judged still before the move"
    after = [t for t, s in transitions if t >= MOVE_AT_S and s == "moving"]
    return round((after[0] - MOVE_AT_S) * 30) if after else np.inf


@pytest.mark.parametrize("noise_mm, first_stop_s", [(6, 1.0), (12, 2.0), (15, 2.0)])
def test_a_still_person_under_tracker_noise_is_judged_still(noise_mm, first_stop_s):
    frames = _frames(seated(noise_mm), seed=7, duration_s=60.0, move=None)
    transitions, vp = judge(frames)
    # stopped after gamma at the shipped noise; at twice that once the frame-to-frame jitter has
    # scaled the prior floor (from 0.5 s on; the floor itself is measured in 8 s)
    assert transitions[0][1] == "stopped" and transitions[0][0] < first_stop_s
    assert [s for t, s in transitions if t > 10.0] == []  # no "moving" in 50 s of stillness
    assert vp.noise_m * 1000 == pytest.approx(noise_mm, rel=0.35)  # measured from the frames
    assert vp.pre_motion(0.4, 0.025).still or vp.pre_motion(0.4, 0.025).spread_m < 0.045


def test_a_still_person_under_12_mm_noise_is_judged_moving_less_than_twice_a_minute():
    # four 130 s streams after the first 10 s (the floor is measured by then): 10 false moves in 8
    # minutes, 5 of them an arm's (the centre of mass against 1 s: 9 and 4; over 40 streams, 73
    # minutes, 87 and 91); the paper's fixed epsilon: ~63 a minute
    user = arms = 0
    for seed in range(1000, 1004):
        vp = VisionPipeline(CAMERA)
        for f in _frames(seated(12), seed, 130.0, None):
            for tr in vp.process(f).transitions:
                if tr.t > 10.0 and tr.state == "moving":
                    user += tr.part == "user"
                    arms += tr.part in ("left_arm", "right_arm")
    assert user < 2 * 8 and arms < 8, (user, arms)


def test_the_papers_fixed_epsilon_sees_a_still_person_moving_under_12_mm_noise():
    transitions, _ = judge(_frames(seated(12), seed=7, duration_s=60.0, move=None), PAPER_RAW)
    assert sum(s == "moving" for t, s in transitions if t > 10.0) > 20  # the bug of issue 16


def test_a_3_cm_head_move_is_judged_moving_within_the_budget():
    lat = [latency_frames(judge(_frames(seated(6), s, MOVE_AT_S + 2.5, "head_3cm"))[0]) for s in range(5)]
    assert max(lat) <= BUDGET_FRAMES, lat
    today = [
        latency_frames(judge(_frames(seated(6), s, MOVE_AT_S + 2.5, "head_3cm"), PAPER_RAW)[0])
        for s in range(5)
    ]
    assert np.median(lat) < np.median(today)  # the onset test sees it sooner than epsilon does


def test_under_12_mm_noise_a_3_cm_head_move_is_seen_within_the_budget_19_times_in_20():
    lat = [latency_frames(judge(_frames(seated(12), s, MOVE_AT_S + 2.5, "head_3cm"))[0]) for s in range(20)]
    assert sum(x <= BUDGET_FRAMES for x in lat) >= 19, lat  # the matched test (the onset test alone: 14)
    no_match = VisionSettings(stillness=StillnessSettings(match_parts=()))
    old = [
        latency_frames(judge(_frames(seated(12), s, MOVE_AT_S + 2.5, "head_3cm"), no_match)[0])
        for s in range(6)
    ]
    assert sum(x <= BUDGET_FRAMES for x in old) <= 4, old  # 3 cm is ~4.5 noise sd over the onset lag


def raise_latencies(noise_mm: float, seeds: int) -> list[float]:
    return [
        latency_frames(judge(_frames(seated(noise_mm), s, MOVE_AT_S + 2.5, "arm_12cm"))[0])
        for s in range(seeds)
    ]


def test_under_12_mm_noise_a_12_cm_hand_raise_is_seen_within_the_budget():
    # the hand 12 cm up and the elbow 6 cm: the arm part moves ~5.4 cm, under an epsilon of ~7 cm
    lat = raise_latencies(12, 40)
    # the arms' matched test on elbow and hand (measured: 34; the centre of mass with 1 s of settled
    # position: 32, and on seeds 0-59 52 against 48)
    assert sum(x <= BUDGET_FRAMES for x in lat) >= 31, lat
    assert sum(x == np.inf for x in lat) <= 1, lat  # missed for 2 s (measured: 0; the centre of mass: 2)


def test_the_arms_matched_test_reads_a_hand_raise_at_more_noise_floors_than_the_centre_of_mass():
    # per axis at 12 mm: elbow 16 mm, hand 30 mm, the shoulder (0.32 of the centre of mass) no move but
    # its noise; weighted by the raise's share over each one's own measured noise, against 2 s of settled
    # position, the same raise (hand 12 cm, elbow 6 cm) 12 frames in reads ~6 % more of its noise floor
    com = StillnessSettings(arm_swing=None, match_arm=replace(ARM_RAISE, history_s=None))
    frames = _frames(seated(12), 1000, 40.0, None)
    read = {}
    for name, s in (("com", com), ("joints", StillnessSettings())):
        st = judge(frames, VisionSettings(stillness=s))[1].stillness
        c = 3  # the right arm's channel within the budget
        h = st._h[c]
        u = np.clip((np.arange(len(h)) - (len(h) - 1 - BUDGET_FRAMES)) / 18, 0, 1)  # 0.6 s, 12 frames in
        moved = 0.464 * 0.06 + 0.22 * 0.12  # the arm part's (centre of mass) share of elbow and hand
        read[name] = moved * float(h @ (u**3 * (10 - 15 * u + 6 * u * u))) / st.sigma_match[c]
    assert read["joints"] > 1.04 * read["com"] > 5.0, read  # measured 5.36 and 5.06; the threshold is 4.7
    w = judge(frames)[1].stillness._W[3]
    assert w[:4].sum() == 0 and w[4:6].sum() == 0 and w[6] > 2 * w[7] > 0  # right elbow over right hand


def test_under_15_mm_noise_a_12_cm_hand_raise_missed_within_the_budget_is_halted_late_not_never():
    # 12 frames in, the arm's ~5.4 cm (hands' noise 37 mm) reads ~4.3 noise floors, under the
    # threshold as often as not; epsilon, raised to ~8 cm, never sees it: the late filter (the whole
    # move and 0.6 s after it) reads ~6.2
    lat = raise_latencies(15, 40)
    assert sum(x <= BUDGET_FRAMES for x in lat) >= 19, lat  # measured: 22 (the centre of mass: 15)
    assert sum(x == np.inf for x in lat) <= 4, lat  # not seen in 2 s (measured: 3; the centre of mass: 4)
    late = [s for s, x in enumerate(lat) if 2 * BUDGET_FRAMES < x < np.inf]
    assert late, lat
    no_late = VisionSettings(stillness=StillnessSettings(match_arm=replace(ARM_RAISE, late_lead_s=None)))
    for s in late:  # seen only by the late filter: without it, never
        assert (
            latency_frames(judge(_frames(seated(15), s, MOVE_AT_S + 2.5, "arm_12cm"), no_late)[0]) == np.inf
        )


def test_the_matched_tests_noise_floor_is_measured_alike_in_every_stream():
    # from the parts' frame-to-frame change (~3 % in 30 s); the filter's own output quantile, before,
    # put the head's at 5.7-7.8 mm over these six 12 s streams, so a 3 cm lean at 15 mm was over the
    # threshold (4.25 floors) in some and under it, even without noise, in others
    floors = []
    for seed in range(6):
        _, vp = judge(_frames(seated(15), seed, 12.0, None))
        floors.append(vp.stillness.sigma_match[:4])
    f = np.array(floors)
    head, arm = f[:, 0], f[:, 2]
    assert head.max() / head.min() < 1.12 and arm.max() / arm.min() < 1.12, f
    assert 4.25 * head.max() < 0.030  # a 3 cm lean passes the head's threshold in every stream


def test_under_12_mm_noise_a_6_cm_shift_of_the_body_is_seen_within_the_budget():
    lat = [latency_frames(judge(_frames(seated(12), s, MOVE_AT_S + 2.5, "shift_6cm"))[0]) for s in range(8)]
    assert max(lat) <= BUDGET_FRAMES, lat  # the torso's matched test on the trunk in the world
    no_trunk = VisionSettings(stillness=StillnessSettings(match_parts=("head", "left_arm", "right_arm")))
    old = [
        latency_frames(judge(_frames(seated(12), s, MOVE_AT_S + 2.5, "shift_6cm"), no_trunk)[0])
        for s in range(8)
    ]
    assert max(old) > BUDGET_FRAMES, old  # epsilon raised to ~7 cm sees it late


@pytest.mark.parametrize("move", ["arm_12cm", "shift_6cm", "shift_12cm"])
def test_moves_of_a_few_cm_halt_no_later_than_today(move):
    for seed in range(3):
        new = latency_frames(judge(_frames(seated(6), seed, MOVE_AT_S + 2.5, move))[0])
        today = latency_frames(judge(_frames(seated(6), seed, MOVE_AT_S + 2.5, move), PAPER_RAW)[0])
        assert new <= min(today + 1, BUDGET_FRAMES + 1), (
            seed,
            new,
            today,
        )  # +1: epsilon from a measured floor


def test_the_filter_follows_a_steady_move_without_lag_and_restarts_after_a_gap():
    f = JointFilter(alpha=0.35)
    base = np.zeros((15, 3))
    for k in range(60):  # 1 cm per frame along x
        out = f.update(SkeletonFrame(k / 30, base + [0.01 * k, 0.0, 0.0]))
    assert out.joints[:, 0] == pytest.approx(0.59, abs=1e-3)  # a constant velocity: no steady lag
    out = f.update(SkeletonFrame(3.0, base))  # 1 s gap: starts again at the measurement
    assert np.allclose(out.joints, 0.0)
    assert 1 <= onset_lag_frames(0.35) <= 3
    rng = np.random.default_rng(0)
    g = JointFilter(alpha=0.35)
    raw = rng.normal(0, 0.01, (300, 15, 3))
    smooth = np.array([g.update(SkeletonFrame(k / 30, raw[k])).joints for k in range(300)])
    assert smooth[30:].std() < 0.7 * raw[30:].std()  # white jitter cut


def test_untrusted_joints_coast_then_hold():
    f = JointFilter(alpha=0.5, max_coast_s=0.1)
    conf = np.ones(15)
    for k in range(10):
        f.update(SkeletonFrame(k / 30, np.full((15, 3), 0.01 * k), confidence=conf))
    low = conf.copy()
    low[0] = 0.0
    outs = [f.update(SkeletonFrame((10 + k) / 30, np.full((15, 3), 5.0), confidence=low)) for k in range(8)]
    assert outs[-1].joints[0, 0] < 0.2  # the untrusted head did not jump to the bad value
    assert outs[-1].joints[0, 0] == pytest.approx(outs[-2].joints[0, 0])  # it holds after coasting


def test_bad_filter_and_stillness_settings_are_refused():
    with pytest.raises(InvalidInputError, match="alpha"):
        JointFilter(alpha=0.0)
    with pytest.raises(InvalidInputError, match="alpha"):
        JointFilter(alpha=float("nan"))


def test_a_second_episode_on_the_same_tracker_starts_from_its_measured_noise_floor():
    first = judge(_frames(seated(12), seed=7, duration_s=20.0, move=None))[1]
    later = _frames(seated(12), seed=8, duration_s=6.0, move=None)
    fresh, carried = VisionPipeline(CAMERA), VisionPipeline(CAMERA)
    carried.adopt_noise_floor(first)
    still = {"fresh": [], "carried": []}
    for f in later:
        for name, vp in (("fresh", fresh), ("carried", carried)):
            vp.process(f)
            if f["t"] > 1.0:
                still[name].append(vp.is_stopped() and vp.pre_motion(0.4, 0.025).still)
    assert carried.noise_m * 1000 == pytest.approx(12, rel=0.35)  # known from the first second
    assert carried.stillness.measured and not fresh.stillness.measured  # measured, not scaled from the prior
    assert np.mean(still["carried"]) > 0.9  # the arm may start after a second or two, not after 8 s
