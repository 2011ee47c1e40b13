"""up(x) / down(x) on the head and torso (issue 12 item 3): words, expectation, the person, learning.

The paper's motion actions include up(x) and down(x) for every body part. On
an arm they lift or lower the arm (tests/test_tasks_posture.py); on the head
a person bends the knees (seated: slumps) and then leans forwards at the hips,
on the torso they bend or stretch the knees. A hidden limit stops the move
short and the robot learns the limit on the head's z as for any other action.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from app.body.parts import BodyState
from app.body.person import HANGING, ON_ARMRESTS, PersonModel, Placement
from app.clock import SimulatedClock
from app.errors import InvalidInputError
from app.expectation import verify_expectation
from app.interaction.phrasing import phrase
from app.interaction.planner import HEAD_LOWER_X_TOL_M, POSTURE_LAST, make_request, plan_interactions
from app.learning.constraints import ConstraintModel
from app.simuser.bodyview import part_values
from app.simuser.limits import parse_limit
from app.simuser.motion import DZ, LEAN, make_state
from app.simuser.profile import load_profile
from app.simuser.reach import DZ_RANGE, BodyKinematics, head_state_for_height
from app.simuser.user import SimulatedUser
from app.vision.camera import load_camera


def quiet(name: str, **changes):
    """A profile without fidgets, dropouts, tremor or distance errors (deterministic moves)."""
    base = dict(fidget_rate_per_min=0.0, dropout_probability=0.0, accuracy_sd=0.0)
    return dataclasses.replace(load_profile(name), **{**base, **changes})


def head_z(kin: BodyKinematics, state: np.ndarray) -> float:
    return float(part_values(kin.joints(state), (("head", "z"),))[0, 0])


def truth_body(user: SimulatedUser) -> BodyState:
    return user.ground_truth().body_state()


def answer(user: SimulatedUser, clock: SimulatedClock, request, seconds: float = 15.0) -> BodyState:
    """Show ``request``, let the person do it, return the body as vision computes it (noise-free)."""
    user.show(request, request.text)
    clock.advance(seconds)
    user.frames_until(clock.now())
    return truth_body(user)


# ---------------------------------------------------------------- the words and the expectation


def test_head_and_torso_requests_in_plain_words():
    assert phrase("down", 0.10, "head") == "Please lower your head 10 cm"
    assert phrase("up", 0.05, "head") == "Please raise your head 5 cm"
    assert phrase("down", 0.10, "torso") == "Please lower yourself 10 cm"
    assert phrase("up", 0.15, "torso") == "Please raise yourself 15 cm"


def test_a_head_request_expects_the_head_lower_and_allows_the_lean_forwards():
    user = SimulatedUser(quiet("tall"), load_camera(), seed=0, clock=SimulatedClock())
    body = truth_body(user)
    r = make_request("down", 0.10, "head", body)
    assert r.text == "Please lower your head 10 cm"
    assert [e.part for e in r.expectations] == ["head"]  # only the head is expected to move
    e = r.expectations[0]
    assert e.expected.position[2] == pytest.approx(body["head"].position[2] - 0.10)
    assert e.tolerance[2] == pytest.approx(0.06)  # its height to a few cm
    assert e.tolerance[0] == pytest.approx(HEAD_LOWER_X_TOL_M)  # a lean brings it forwards
    torso = make_request("down", 0.10, "torso", body)
    assert {e.part for e in torso.expectations} == {"head", "torso", "left_arm", "right_arm"}


@pytest.mark.parametrize("amount", [0.0, -0.1, math.nan, math.inf])
def test_a_bad_amount_is_refused_with_what_is_valid(amount):
    user = SimulatedUser(quiet("tall"), load_camera(), seed=0, clock=SimulatedClock())
    with pytest.raises(InvalidInputError, match="amount must be positive"):
        make_request("down", amount, "head", truth_body(user))


def test_an_unknown_part_or_action_is_refused():
    user = SimulatedUser(quiet("tall"), load_camera(), seed=0, clock=SimulatedClock())
    with pytest.raises(InvalidInputError, match="body part"):
        make_request("down", 0.1, "neck", truth_body(user))
    with pytest.raises(InvalidInputError, match="action"):
        make_request("duck", 0.1, "head", truth_body(user))


# ---------------------------------------------------------------- how the person moves


def test_standing_person_lowers_the_head_with_the_knees_then_leans():
    kin = BodyKinematics(PersonModel(1.83))
    s0 = make_state(Placement(0.8, 0.0, 0.0), HANGING, HANGING)
    z0 = head_z(kin, s0)
    knees = head_state_for_height(kin, s0, -0.10)
    assert head_z(kin, knees) == pytest.approx(z0 - 0.10, abs=2e-3)
    assert knees[LEAN] == 0.0 and knees[DZ] == pytest.approx(-0.10, abs=2e-3)
    deep = head_state_for_height(kin, s0, -0.35)  # more than the knees give (25 cm): a lean as well
    assert deep[DZ] == pytest.approx(DZ_RANGE[False][0])
    assert deep[LEAN] > 0.1
    assert head_z(kin, deep) == pytest.approx(z0 - 0.35, abs=3e-3)


def test_seated_person_slumps_then_leans_and_raising_undoes_the_lean_first():
    kin = BodyKinematics(PersonModel(1.83, seated=True))
    s0 = make_state(Placement(0.9, 0.0, 0.0), ON_ARMRESTS, ON_ARMRESTS)
    z0 = head_z(kin, s0)
    low = head_state_for_height(kin, s0, -0.15)
    assert low[DZ] == pytest.approx(DZ_RANGE[True][0])  # slumped as far as a chair allows (8 cm)
    assert low[LEAN] > 0.0
    assert head_z(kin, low) == pytest.approx(z0 - 0.15, abs=3e-3)
    back = head_state_for_height(kin, low, +0.05)  # raise it 5 cm: less lean, the same slump
    assert back[DZ] == pytest.approx(low[DZ])
    assert 0.0 < back[LEAN] < low[LEAN]
    assert head_z(kin, back) == pytest.approx(z0 - 0.10, abs=3e-3)
    top = head_state_for_height(kin, s0, +1.0)  # far beyond the body's range: as far as it goes
    assert top[LEAN] == 0.0 and top[DZ] == pytest.approx(DZ_RANGE[True][1])


def test_simulated_person_follows_down_on_the_head_and_the_check_is_met():
    clock = SimulatedClock()
    user = SimulatedUser(quiet("tall_wheelchair"), load_camera(), seed=1, clock=clock)
    before = truth_body(user)
    r = make_request("down", 0.12, "head", before)
    after = answer(user, clock, r)
    assert after.value("head", "z") == pytest.approx(before.value("head", "z") - 0.12, abs=0.01)
    assert after.value("head", "x") < before.value("head", "x") - 0.03  # the lean brought it forwards
    assert verify_expectation(r.expectations, after).met


def test_a_head_limit_stops_down_short_and_teaches_head_z_with_the_papers_confidence():
    profile = quiet("tall_wheelchair")
    clock = SimulatedClock()
    user = SimulatedUser(profile, load_camera(), seed=2, clock=clock)
    before = truth_body(user)
    bound = round(before.value("head", "z") - 0.04, 3)
    user = SimulatedUser(
        dataclasses.replace(profile, limits=(*profile.limits, parse_limit(f"head.z > {bound}"))),
        load_camera(),
        seed=2,
        clock=clock,
    )
    r = make_request("down", 0.15, "head", truth_body(user))
    after = answer(user, clock, r)
    assert after.value("head", "z") == pytest.approx(bound, abs=0.005)  # stopped at the limit
    result = verify_expectation(r.expectations, after)
    assert not result.met
    model, changes = ConstraintModel().infer(r, result, after)
    (c,) = model.constraints
    assert (c.part, c.axis, c.op) == ("head", "z", ">")
    assert c.bound == pytest.approx(after.value("head", "z"), abs=0.02)
    assert [ch.kind for ch in changes] == ["inferred"]
    assert c.confidence(1.0) == 1.0  # the paper's initial confidence while Ns = Nf = 0
    again, _ = model.infer(r, result, after)  # stopped short at it once more: Ns + 1
    (c2,) = again.constraints
    assert c2.ns == c.ns + 1 and c2.confidence(1.0) == pytest.approx(c2.ns / (c2.ns + c2.nf))


def test_up_on_the_head_beyond_a_limit_stops_short_and_teaches_head_z_below():
    profile = quiet("tall")
    clock = SimulatedClock()
    probe = SimulatedUser(profile, load_camera(), seed=3, clock=SimulatedClock())
    bound = round(probe.ground_truth().body_state().value("head", "z") + 0.02, 3)  # 2 cm on the toes
    limited = dataclasses.replace(profile, limits=(parse_limit(f"head.z < {bound}"),))
    user = SimulatedUser(limited, load_camera(), seed=3, clock=clock)
    r = make_request("up", 0.10, "head", truth_body(user))
    after = answer(user, clock, r)
    assert after.value("head", "z") == pytest.approx(bound, abs=0.005)
    result = verify_expectation(r.expectations, after)
    model, _ = ConstraintModel().infer(r, result, after)
    (c,) = model.constraints
    assert (c.part, c.axis, c.op) == ("head", "z", "<")
    assert c.bound == pytest.approx(bound, abs=0.02)


def test_down_on_the_torso_bends_the_knees_and_moves_every_part():
    clock = SimulatedClock()
    user = SimulatedUser(quiet("tall"), load_camera(), seed=4, clock=clock)
    before = truth_body(user)
    r = make_request("down", 0.10, "torso", before)
    after = answer(user, clock, r)
    for part in ("head", "torso", "left_arm", "right_arm"):
        assert after.value(part, "z") == pytest.approx(before.value(part, "z") - 0.10, abs=0.01)
    assert verify_expectation(r.expectations, after).met


def test_the_engine_asks_the_posture_last_after_the_turn():
    """Lifted while still facing the robot, a seated person's hand came within the camera's range."""
    user = SimulatedUser(quiet("tall_wheelchair"), load_camera(), seed=5, clock=SimulatedClock())
    body = truth_body(user)
    z = {"left_arm": body.value("left_arm", "z") + 0.15, "head": body.value("head", "z") - 0.10}
    target = (0.95, 0.0, math.radians(30))
    paper = plan_interactions(body, target, z_targets=z)
    assert [(r.action, r.part) for r in paper] == [
        ("forwards", "torso"),
        ("up", "left_arm"),
        ("down", "head"),
        ("turn_left", "torso"),
    ]
    ours = plan_interactions(body, target, settings=POSTURE_LAST, z_targets=z)
    assert [(r.action, r.part) for r in ours] == [
        ("forwards", "torso"),
        ("turn_left", "torso"),
        ("up", "left_arm"),
        ("down", "head"),
    ]
    assert ours[2].text == "Please raise your left arm 15 cm"
