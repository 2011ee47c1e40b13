"""Stop detection: the paper's rule, checked against a brute-force window scan and on real recordings."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from app.body.parts import BODY_PARTS, BodyPartPose, BodyState, check_part
from app.errors import InvalidInputError, UnknownNameError
from app.geometry import Pose, quat_from_axis_angle
from app.vision.pipeline import VisionPipeline
from app.vision.sources import FileSource
from app.vision.stop import STOP_PARTS, StopDetector

EPS_M, EPS_RAD, GAMMA, MAX_GAP = 0.0405, math.radians(10.5), 0.5, 0.2


def _state(t: float, poses: dict[str, tuple[np.ndarray, np.ndarray]]) -> BodyState:
    parts = {p: BodyPartPose(check_part(p), Pose(pos, q)) for p, (pos, q) in poses.items()}
    return BodyState(t, parts, 0.0)


def _reference(times, poses, i) -> dict[str, bool]:
    """The paper's rule by a full scan: stopped at sample i?"""
    t = times[i]
    window = [k for k in range(i + 1) if times[k] >= t - GAMMA]
    covered = window[0] > 0  # an older sample was seen
    gaps = [times[k] - times[k - 1] for k in window if k > 0]
    ok = covered and (not gaps or max(gaps) <= MAX_GAP)
    out = {}
    for part in BODY_PARTS:
        p_t, q_t = poses[i][part]
        still = ok
        for k in window:
            p_k, q_k = poses[k][part]
            still &= float(((p_k - p_t) ** 2).sum()) < EPS_M**2
            still &= abs(float(q_k @ q_t)) > math.cos(EPS_RAD / 2)
        out[part] = still
    out["user"] = all(out[p] for p in BODY_PARTS)
    return out


block = st.tuples(
    st.sampled_from(["still", "tremor", "tremor", "move"]),
    st.integers(1, 25),  # frames in the block
    st.sampled_from([1 / 30, 1 / 30, 1 / 15, 0.25]),  # frame gap; 0.25 s is a dropout
    st.integers(0, 2**16),  # seed of the block's motion
)
_STEP = {"still": (0, 0), "tremor": (4, 1), "move": (25, 6)}  # max |mm| per axis, max |deg| per frame


@settings(max_examples=80, deadline=None)
@given(st.lists(block, min_size=1, max_size=8))
def test_detector_equals_the_brute_force_rule(blocks):
    det = StopDetector(GAMMA, EPS_M, EPS_RAD, MAX_GAP, confirm_s=0.0)
    axis = np.array([0.3, -0.2, 1.0])
    t, times, poses = 0.0, [], []
    cur = {p: (np.array([1.5, 0.0, 1.0]), 0) for p in BODY_PARTS}
    state = dict.fromkeys(STOP_PARTS, False)
    for regime, frames, dt, seed in blocks:
        rng = np.random.default_rng(seed)
        mm, deg = _STEP[regime]
        for _ in range(frames):
            t += dt
            for part in BODY_PARTS:
                pos, angle = cur[part]
                d = rng.integers(-mm, mm + 1, 3) * 1e-3  # whole millimetres and degrees: no ties
                cur[part] = (pos + d, angle + int(rng.integers(-deg, deg + 1)))
            sample = {p: (pos, quat_from_axis_angle(axis, math.radians(a))) for p, (pos, a) in cur.items()}
            times.append(t)
            poses.append(sample)
            for tr in det.update(_state(t, sample)):
                assert tr.t == t and state[tr.part] != (tr.state == "stopped")
                state[tr.part] = tr.state == "stopped"
            expected = _reference(times, poses, len(times) - 1)
            assert state == expected
            assert all(det.is_stopped(p) == expected[p] for p in STOP_PARTS)


@settings(max_examples=30, deadline=None)
@given(st.floats(0.3, 1.0), st.integers(40, 200), st.integers(0, 2**16))
def test_a_still_noisy_person_becomes_stopped_after_gamma_and_stays_so(gamma, n, seed):
    rng = np.random.default_rng(seed)
    det = StopDetector(gamma_s=gamma)
    first = None
    for k in range(n):
        sample = {
            p: (np.array([1.5, 0.0, 1.0]) + rng.normal(0, 0.004, 3), np.array([0, 0, 0, 1.0]))
            for p in BODY_PARTS
        }
        for tr in det.update(_state(k / 30, sample)):
            assert tr.state == "stopped"
            first = tr.t if tr.part == "user" else first
    if n / 30 > gamma + 0.2:
        assert first is not None and gamma <= first <= gamma + 0.1 + 2 / 30
    assert det.exact_checks <= n  # bounds decide nearly every frame


def test_moving_is_reported_at_once_and_stopped_after_confirmation():
    det = StopDetector(gamma_s=0.5, epsilon_m=0.04, confirm_s=0.1)
    out = []
    for k in range(90):
        t = k / 30
        x = 1.5 + (0.01 * (k - 30) if 30 <= k < 50 else 0.2 if k >= 50 else 0.0)  # 1 cm per frame
        sample = {p: (np.array([x, 0.0, 1.0]), np.array([0, 0, 0, 1.0])) for p in BODY_PARTS}
        out += [tr for tr in det.update(_state(t, sample)) if tr.part == "user"]
    states = [(round(tr.t * 30), tr.state) for tr in out]
    assert states[0] == (19, "stopped")  # covered at frame 16 (t > gamma), then 0.1 s confirmed
    assert states[1] == (34, "moving")  # 4 cm from the still past
    assert states[2][1] == "stopped" and states[2][0] >= 50 + 15  # gamma after the last move
    assert len(states) == 3


def test_a_tracker_dropout_means_moving_until_a_full_window_is_seen_again():
    det = StopDetector(gamma_s=0.5, max_gap_s=0.2, confirm_s=0.0)
    still = {p: (np.array([1.5, 0.0, 1.0]), np.array([0, 0, 0, 1.0])) for p in BODY_PARTS}
    for k in range(30):
        det.update(_state(k / 30, still))
    assert det.is_stopped()
    tr = det.update(_state(2.0, still))  # 1 s without frames
    assert [(x.part, x.state) for x in tr if x.part == "user"] == [("user", "moving")]
    t = 2.0
    while not det.is_stopped():
        t += 1 / 30
        det.update(_state(t, still))
    assert t >= 2.5 - 1e-9


def test_orientation_counts_with_q_equal_to_minus_q():
    det = StopDetector(gamma_s=0.3, confirm_s=0.0)
    q = quat_from_axis_angle(np.array([0, 0, 1.0]), 0.4)
    for k in range(20):
        sign = 1.0 if k % 2 else -1.0  # the same orientation, alternating signs
        sample = {p: (np.array([1.5, 0.0, 1.0]), sign * q) for p in BODY_PARTS}
        det.update(_state(k / 30, sample))
    assert det.is_stopped()
    turned = {
        p: (np.array([1.5, 0.0, 1.0]), quat_from_axis_angle(np.array([0, 0, 1.0]), 0.4 + 0.25))
        for p in BODY_PARTS
    }
    assert {tr.part for tr in det.update(_state(1.0, turned))} == set(STOP_PARTS)


def test_bad_settings_and_samples_are_refused():
    for kwargs in (
        {"gamma_s": 0.0},
        {"epsilon_m": -1.0},
        {"epsilon_rad": 4.0},
        {"confirm_s": 2.0},
        {"max_gap_s": 0},
    ):
        with pytest.raises(InvalidInputError):
            StopDetector(**kwargs)
    det = StopDetector()
    still = {p: (np.zeros(3), np.array([0, 0, 0, 1.0])) for p in BODY_PARTS}
    det.update(_state(1.0, still))
    with pytest.raises(InvalidInputError):
        det.update(_state(1.0, still))
    with pytest.raises(UnknownNameError):
        det.is_stopped("left_leg")


def _segments(path: Path) -> dict[str, list[tuple[str, float, float]]]:
    """(state, start, end) per part of a real recording through the whole pipeline."""
    pipeline = VisionPipeline()
    marks: dict[str, list[tuple[str, float]]] = {p: [("moving", 0.0)] for p in STOP_PARTS}
    t0 = t = None
    for item in FileSource(path):
        upd = pipeline.process(item.raw)
        if upd.body is None:
            continue
        t0 = upd.body.t if t0 is None else t0
        t = upd.body.t - t0
        for tr in upd.transitions:
            marks[tr.part].append((tr.state, t))
    out = {}
    for part, m in marks.items():
        ends = [s for _, s in m[1:]] + [t]
        out[part] = [(state, start, end) for (state, start), end in zip(m, ends, strict=True)]
    return out


def _stopped_over(segs, start: float, end: float) -> bool:
    return any(s == "stopped" and a <= start and b >= end for s, a, b in segs)


def _moving_spans(segs, start: float, end: float) -> list[tuple[float, float]]:
    return [(a, b) for s, a, b in segs if s == "moving" and b > start and a < end]


def _positions(path: Path, part: str) -> tuple[np.ndarray, np.ndarray]:
    """(times [s from the first frame], positions [m]) of a part over a recording's accepted frames."""
    pipeline, ts, ps = VisionPipeline(), [], []
    for item in FileSource(path):
        upd = pipeline.process(item.raw)
        if upd.body is not None:
            ts.append(upd.body.t)
            ps.append(upd.body[part].position)
    return np.array(ts) - ts[0], np.array(ps)


def _moved_m(path: Path, part: str, start: float, end: float) -> float:
    """Largest horizontal spread [m] of a part's recorded position over [start, end]."""
    t, p = _positions(path, part)
    return float(np.ptp(p[(t >= start) & (t <= end)][:, :2], axis=0).max())


def _moved_against_trunk_m(path: Path, part: str, start: float, end: float) -> float:
    """Distance [m] a part moved against the torso between the mean of its first and last 0.2 s."""
    t, p = _positions(path, part)
    rel = p - _positions(path, "torso")[1]
    first = rel[(t >= start) & (t <= start + 0.2)].mean(axis=0)
    last = rel[(t >= end - 0.2) & (t <= end)].mean(axis=0)
    return float(np.linalg.norm(last - first))


def test_real_recording_steps_back_stands_raises_the_right_hand_twice_and_steps_forward(kinect2_recording):
    segs = _segments(kinect2_recording("joints"))
    # steps back in the first 2 s (the head still 14 mm back from 1.9 to 2.3 s, so it is stopped
    # gamma after that, ~2.65 s), then the trunk stands still until the step forward, which starts
    # slowly at ~8.6 s (the torso 3 cm forward by 9.4 s) and is seen at ~9.5 s by epsilon alone
    for part in ("torso", "head", "left_arm"):
        assert segs[part][-1][0] == "moving" and segs[part][-1][1] > 8.6, (part, segs[part])
        assert (
            _moved_m(kinect2_recording("joints"), part, segs[part][-1][1], segs[part][-1][1] + 0.6) > 0.03
        )  # a real move
    assert _stopped_over(segs["torso"], 2.7, 9.3), segs["torso"]
    # the left arm sinks ~3.5 cm against the trunk from 7.0 to 7.8 s (the elbow bends): a real move,
    # which the arms' matched test sees (from ~7.6 s, before its end); still before it, and moving
    # only around it
    assert _stopped_over(segs["left_arm"], 2.7, 7.0), segs["left_arm"]
    for a, b in _moving_spans(segs["left_arm"], 2.7, 8.9):
        assert a >= 7.0 and b <= 8.9, segs["left_arm"]
        assert _moved_against_trunk_m(kinect2_recording("joints"), "left_arm", a - 1.0, a + 0.4) > 0.03
    # the head leans ~3 cm with the second hand raise (4.8-5.5 s): a move of the head the
    # robot must halt for (issue 16); stopped before and after it, moving once, within the raise
    head = _moving_spans(segs["head"], 2.7, 8.9)
    assert len(head) <= 1, segs["head"]
    if head:
        ((a, b),) = head
        assert _stopped_over(segs["head"], 2.7, a) and _stopped_over(segs["head"], b, 8.9), segs["head"]
        assert any(ra <= a and b <= rb + 0.1 for ra, rb in _moving_spans(segs["right_arm"], 3.0, 9.0))
        assert (
            _moved_m(kinect2_recording("joints"), "head", a - 0.2, b) > 0.025
        )  # the recorded head really moved
    else:
        assert _stopped_over(segs["head"], 2.7, 8.9), segs["head"]
    # ... while the right hand goes up twice: two moving spans between 3 and 9 s
    raises = _moving_spans(segs["right_arm"], 3.0, 9.0)
    assert len(raises) >= 2 and raises[0][1] - raises[0][0] > 1.0
    # the user as a whole moves whenever the right arm does
    assert len(_moving_spans(segs["user"], 3.0, 9.0)) >= 2


@pytest.mark.parametrize("name", ["Ges02_balancinghands", "Ges04_comehere", "Ges06_chickenwing"])
def test_real_recordings_arms_move_while_the_torso_stays(name, kinect2_recording):
    segs = _segments(kinect2_recording(name))
    end = segs["torso"][-1][2]
    assert _stopped_over(segs["torso"], 1.0, end - 0.1), segs["torso"]
    moving = [b - a for arm in ("left_arm", "right_arm") for a, b in _moving_spans(segs[arm], 1.0, end)]
    assert max(moving) > 1.5  # a gesture lasting seconds


def test_real_recording_of_a_person_standing_still_is_stopped_after_gamma(kinect2_recording):
    segs = _segments(kinect2_recording("Ges06_chickenwing"))
    assert segs["head"][1][0] == "stopped" and segs["head"][1][1] == pytest.approx(0.6 + 0.1, abs=0.05)
    assert len(segs["head"]) == 2  # and never moves again
