"""verify_expectation: per part, per dimension, with q == -q and signed shortfalls."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from app.body.parts import BodyPartPose, BodyState, check_part
from app.errors import InvalidInputError, UnknownNameError
from app.expectation import Expectation, verify_expectation
from app.geometry import Pose, quat_from_axis_angle, quat_from_yaw, quat_multiply
from app.skeleton import SkeletonFrame
from app.vision.body_parts import body_state

TOL = np.array([0.05, 0.05, 0.05, 0.1, 0.1, 0.1, 0.1])


@pytest.fixture(scope="module")
def _body(person_joints):
    def _body(x=1.5, y=0.0, yaw=0.0) -> BodyState:
        return body_state(SkeletonFrame(0.0, person_joints(x, y, yaw), "world"))

    return _body


def _expect(body: BodyState, part: str, dx=0.0, dy=0.0, dz=0.0, yaw=0.0, tol=TOL) -> Expectation:
    p = body[part]
    pose = Pose(p.position + [dx, dy, dz], quat_multiply(quat_from_yaw(yaw), p.quat))
    return Expectation(BodyPartPose(check_part(part), pose), tol)


def test_a_user_where_expected_meets_every_expectation(_body):
    body = _body()
    result = verify_expectation([_expect(body, p) for p in body.parts], body)
    assert result.met and set(result.parts) == set(body.parts) and result.failed_parts() == []
    for check in result.parts.values():
        assert check.met and check.within.all() and np.allclose(check.errors, 0) and check.shortfall == {}


def test_a_user_who_stopped_short_of_forwards_shows_which_axis_and_how_much(_body):
    # asked to come 0.3 m forwards (-x); stopped after 0.1 m
    start = _body(1.5)
    now = _body(1.4)
    e = _expect(start, "torso", dx=-0.3)
    result = verify_expectation([e], now)
    check = result.parts["torso"]
    assert not result.met and result.failed_parts() == ["torso"]
    assert check.within.tolist() == [False] + [True] * 6
    assert check.errors[0] == pytest.approx(0.2)  # actual - expected
    assert check.shortfall == {"x": pytest.approx(-0.2)}  # 0.2 m further along -x was needed


def test_a_turn_that_fell_short_reports_a_yaw_shortfall(_body):
    start, now = _body(yaw=0.0), _body(yaw=0.2)
    result = verify_expectation([_expect(start, "head", yaw=0.6)], now)
    assert not result.met
    assert result.parts["head"].shortfall["yaw"] == pytest.approx(0.4, abs=1e-9)
    assert set(result.parts["head"].shortfall) == {"yaw"}


def test_tolerances_can_be_overridden_for_all_or_per_expectation(_body):
    start, now = _body(1.5), _body(1.46)
    e = [_expect(start, "torso"), _expect(start, "head")]
    assert verify_expectation(e, now).met  # 4 cm is within 5 cm
    assert not verify_expectation(e, now, np.full(7, 0.01)).met
    per = np.vstack([np.full(7, 0.01), np.full(7, 0.1)])
    r = verify_expectation(e, now, per)
    assert not r.parts["torso"].met and r.parts["head"].met


def test_bad_requests_are_refused(_body):
    body = _body()
    e = _expect(body, "torso")
    with pytest.raises(InvalidInputError):
        verify_expectation([e, e], body)
    with pytest.raises(InvalidInputError):
        verify_expectation([e], body, np.zeros(7))
    with pytest.raises(InvalidInputError):
        verify_expectation([e], body, np.ones((2, 7)))
    partial = BodyState(0.0, {"head": body["head"]}, 0.0)
    with pytest.raises(UnknownNameError):
        verify_expectation([e], partial)


unit = st.floats(-1.0, 1.0, allow_nan=False)


@settings(max_examples=200, deadline=None)
@given(
    st.tuples(unit, unit, unit),
    st.floats(-math.pi, math.pi),
    st.tuples(st.floats(-0.2, 0.2), st.floats(-0.2, 0.2), st.floats(-0.2, 0.2)),
    st.floats(-0.5, 0.5),
    st.booleans(),
)
def test_property_the_check_is_the_per_dimension_rule_and_blind_to_the_quaternion_sign(
    axis, angle, offset, dangle, flip
):
    a = np.array(axis) if np.linalg.norm(axis) > 1e-3 else np.array([0.0, 0.0, 1.0])
    q_exp = quat_from_axis_angle(a, angle)
    q_act = quat_from_axis_angle(a, angle + dangle)
    expected = BodyPartPose("torso", Pose(np.array([1.5, 0.0, 1.2]), q_exp))
    actual = BodyPartPose("torso", Pose(np.array([1.5, 0.0, 1.2]) + offset, -q_act if flip else q_act))
    state = BodyState(0.0, {"torso": actual}, 0.0)
    check = verify_expectation([Expectation(expected, TOL)], state).parts["torso"]
    # the error uses the actual quaternion with the sign nearest the expected one
    q_near = q_act if np.dot(q_act, q_exp) >= 0 else -q_act
    assert np.allclose(check.errors, np.concatenate([offset, q_near - q_exp]), atol=1e-9)
    assert check.within.tolist() == (np.abs(check.errors) <= TOL).tolist()
    assert check.met == bool(check.within.all())
    for i, ax in enumerate("xyz"):
        assert (ax in check.shortfall) == (not check.within[i])
        if ax in check.shortfall:
            assert check.shortfall[ax] == pytest.approx(-offset[i])  # expected - actual
    assert ("yaw" in check.shortfall) == (not check.within[3:].all())
    # flipping the sign of the actual quaternion never changes the verdict
    other = BodyState(0.0, {"torso": BodyPartPose("torso", Pose(actual.position, -actual.quat))}, 0.0)
    assert verify_expectation([Expectation(expected, TOL)], other).met == check.met
