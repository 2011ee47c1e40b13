"""The second witness of an answer (app/engine/response.py): a turn the stop test cannot see.

A 15 degree turn over a person's shortest move never reads as "moving" with
the paper's 10 degrees per 0.6 s; without this the engine waited 15 s, asked
again (one more request) and the person turned a second time.
"""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest

from app.clock import SimulatedClock
from app.engine.response import STEADY_S, ResponseWatch
from app.interaction.planner import expected_body, make_request
from app.simuser.profile import load_profile
from app.simuser.user import SimulatedUser
from app.vision.camera import load_camera
from app.vision.pipeline import VisionPipeline


def feed_turn(watch, body, angles_deg, dt=1 / 30, t0=0.0):
    t = t0
    for a in angles_deg:
        watch.feed(t, expected_body(body, "turn_right", math.radians(a)) if a > 0 else body)
        t += dt
    return t - dt


def test_a_turn_made_and_held_is_an_answer_once_steady():
    body_of = _body()
    r = make_request("turn_right", math.radians(15), "torso", body_of)
    w = ResponseWatch(r, body_of)
    n_hold = int(STEADY_S * 30) + 2
    turn = list(np.linspace(0.0, 15.0, 57))  # 1.9 s of turning
    t = feed_turn(w, body_of, turn)
    assert not w.answered(t)  # just arrived: not steady for a second yet
    t = feed_turn(w, body_of, [15.0] * n_hold, t0=t + 1 / 30)
    assert w.answered(t)
    assert w.moved(expected_body(body_of, "turn_right", math.radians(15))) == pytest.approx(math.radians(15))


def test_no_move_a_move_the_other_way_or_a_move_under_way_is_no_answer():
    b = _body()
    r = make_request("turn_right", math.radians(15), "torso", b)
    still = ResponseWatch(r, b)
    assert not still.answered(feed_turn(still, b, [0.0] * 60))  # a person who has not moved yet
    other = ResponseWatch(r, b)
    t = 0.0
    for _ in range(60):  # turned left instead, and held it
        other.feed(t, expected_body(b, "turn_left", math.radians(15)))
        t += 1 / 30
    assert not other.answered(t - 1 / 30)
    turning = ResponseWatch(r, b)
    assert not turning.answered(feed_turn(turning, b, list(np.linspace(0.0, 15.0, 60))))  # still turning


def test_a_small_move_is_left_to_the_timeout_and_the_check():
    b = _body()
    r = make_request("backwards", 0.30, "torso", b)
    w = ResponseWatch(r, b)
    t = 0.0
    for _ in range(60):  # 3 cm: within the tracker's reach of noise and the tolerance (6 cm)
        w.feed(t, expected_body(b, "backwards", 0.03))
        t += 1 / 30
    assert not w.answered(t - 1 / 30)
    assert w.need == pytest.approx(0.06)


def _body():
    user = SimulatedUser(load_profile("short"), load_camera(), seed=0, clock=SimulatedClock())
    return user.ground_truth().body_state()


def test_the_answer_has_begun_once_displaced_beyond_the_noise_and_only_a_later_stop_counts():
    b = _body()
    r = make_request("forwards", 0.45, "torso", b)
    w = ResponseWatch(r, b, noise_m=0.006)
    assert w.start_need == pytest.approx(0.018)  # 3 noise floors, under the 6 cm need
    w.feed(0.0, expected_body(b, "forwards", 0.01))  # within the noise
    w.feed(0.1, expected_body(b, "forwards", 0.03))  # an excursion past it ...
    w.feed(0.2, expected_body(b, "forwards", 0.005))  # ... and back: no beginning
    assert w.displaced_since() is None and not w.begun(0.2, 0.2)
    w.feed(0.3, expected_body(b, "backwards", 0.05))  # the other way: no beginning either
    assert not w.begun(0.3, 0.3)
    for k in range(4, 12):  # the person comes closer
        w.feed(k / 10, expected_body(b, "forwards", 0.02 * (k - 3)))
    assert w.displaced_since() == pytest.approx(0.4)
    assert not w.begun(0.35, 1.1)  # a stop reported before the move began: not this move's
    assert w.begun(1.1, 1.1)


def test_a_move_the_stop_test_did_not_see_has_begun_once_answered():
    b = _body()
    r = make_request("turn_right", math.radians(15), "torso", b)
    w = ResponseWatch(r, b)
    t = feed_turn(w, b, list(np.linspace(0.0, 15.0, 57)) + [15.0] * (int(STEADY_S * 30) + 2))
    assert w.answered(t) and w.begun(stopped_since=-1.0, t=t)  # the stop test's stop: before the request


def test_the_noise_floor_scales_where_the_answer_begins_never_past_the_need():
    b = _body()
    r = make_request("forwards", 0.45, "torso", b)
    assert ResponseWatch(r, b).start_need == pytest.approx(3 * 0.0065)  # the prior when not measured
    assert ResponseWatch(r, b, noise_m=0.05).start_need == pytest.approx(0.06)  # capped at the need


def _windows_a_still_arm_reads_as_begun(own_floor: bool) -> tuple[int, int]:
    """(windows in which the answer had begun, windows): a still seated person behind a tracker whose
    hands err by 4 cm (elbows 1.5 cm, the trunk the shipped 6 mm), through the real vision pipeline,
    asked to raise the right arm 15 cm every 5 s from 20 s on (the floor measured by then), each
    request watched for 10 s, with the floors the engine passes (``own_floor``: each asked part's,
    ``VisionPipeline.noise_floor_m``) or the trunk's (``noise_m``: before)."""
    profile = replace(load_profile("tall_wheelchair"), hand_noise_sd_m=0.04, limb_noise_sd_m=0.015)
    user = SimulatedUser(profile, load_camera(), seed=4, clock=SimulatedClock())
    vision = VisionPipeline(load_camera())
    bodies = [u.body for f in user.frames_until(20.0) if (u := vision.process(f)).body is not None]
    r = make_request("up", 0.15, "right_arm", bodies[-1])
    noise = {p: vision.noise_floor_m(p) for p in r.parts} if own_floor else vision.noise_m
    bodies += [u.body for f in user.frames_until(60.0) if (u := vision.process(f)).body is not None]
    begun = n = 0
    for t0 in np.arange(20.0, 50.1, 5.0):
        window = [b for b in bodies if t0 - 1e-6 <= b.t <= t0 + 10.0]
        w = ResponseWatch(make_request("up", 0.15, "right_arm", window[0]), window[0], noise_m=noise)
        seen = False
        for b in window[1:]:
            w.feed(b.t, b)
            seen |= w.displaced_since() is not None
        begun, n = begun + seen, n + 1
    return begun, n


def test_a_still_arm_behind_a_tracker_with_noisy_hands_has_not_begun_to_answer_an_arm_request():
    # judged against the trunk's floor (3 x ~7 mm) the arm's own noise (its floor ~14 mm here) reads as
    # an answer begun in nearly every window, so a noise "moving, then stopped" would be judged a stop
    # short and teach a limit; against its own, now and then, as a still trunk does against its own
    begun, n = _windows_a_still_arm_reads_as_begun(own_floor=True)
    assert begun <= n // 3, (begun, n)  # measured: 2 of 7
    before, n = _windows_a_still_arm_reads_as_begun(own_floor=False)
    assert before >= n - 1, (before, n)  # measured: 6 of 7
