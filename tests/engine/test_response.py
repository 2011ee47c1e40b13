"""The second witness of an answer (app/engine/response.py): a turn the stop test cannot see.

A 15 degree turn over a person's shortest move never reads as "moving" with
the paper's 10 degrees per 0.6 s; without this the engine waited 15 s, asked
again (one more request) and the person turned a second time.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from app.clock import SimulatedClock
from app.engine.response import STEADY_S, ResponseWatch
from app.interaction.planner import expected_body, make_request
from app.simuser.profile import load_profile
from app.simuser.user import SimulatedUser
from app.vision.camera import load_camera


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
