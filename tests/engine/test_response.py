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
