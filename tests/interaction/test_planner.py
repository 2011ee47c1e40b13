"""planInteractions: the paper's order, skipped axes, and expectations for the parts moved."""

import math

import numpy as np
import pytest

from app.errors import InvalidInputError
from app.geometry import quat_angle, quat_from_yaw
from app.interaction.planner import (
    InteractionSettings,
    current_placement,
    expected_body,
    make_request,
    plan_interactions,
    rebase_request,
)

ALL = ("head", "torso", "left_arm", "right_arm")


def test_order_is_x_then_y_then_z_then_rotation(person_body):
    body = person_body(x=1.1, y=0.1)
    reqs = plan_interactions(body, (0.7, -0.1, math.radians(20)), z_targets={"left_arm": 1.3})
    assert [r.action for r in reqs] == ["forwards", "left", "up", "turn_left"]
    assert [r.amount for r in reqs][:2] == pytest.approx([0.4, 0.2])
    assert reqs[3].amount == pytest.approx(math.radians(20))
    assert reqs[0].text == "Please move 40 cm towards me"
    assert reqs[3].text == "Please turn 20 degrees to your left"


def test_axes_within_tolerance_are_skipped(person_body):
    body = person_body(x=0.7, y=0.0)
    assert plan_interactions(body, (0.72, -0.03, math.radians(3))) == ()
    (only,) = plan_interactions(body, (0.72, 0.3, 0.0))
    assert (only.action, only.part) == ("right", "torso")
    loose = InteractionSettings(skip_m=0.5)
    assert plan_interactions(body, (1.0, 0.3, 0.0), settings=loose) == ()


@pytest.mark.parametrize(
    ("target", "action"),
    [
        ((1.0, 0, 0), "backwards"),
        ((0.5, 0, 0), "forwards"),
        ((0.7, -0.3, 0), "left"),
        ((0.7, 0.3, 0), "right"),
        ((0.7, 0, -0.5), "turn_right"),
    ],
)
def test_direction_follows_the_users_side(target, action, person_body):
    (r,) = plan_interactions(person_body(x=0.7), target)
    assert r.action == action


def test_torso_requests_expect_every_part_shifted(person_body):
    body = person_body(x=1.0)
    (r,) = plan_interactions(body, (0.7, 0.0, 0.0))
    assert sorted(e.part for e in r.expectations) == sorted(ALL)
    for e in r.expectations:
        np.testing.assert_allclose(e.expected.position, body[e.part].position + [-0.3, 0, 0], atol=1e-9)
        assert quat_angle(e.expected.quat, body[e.part].quat) < 1e-9


def test_arm_request_expects_only_that_arm_raised(person_body):
    body = person_body()
    r = make_request("up", 0.2, "left_arm", body)
    assert [e.part for e in r.expectations] == ["left_arm"]
    np.testing.assert_allclose(r.expectations[0].expected.position, body["left_arm"].position + [0, 0, 0.2])
    after = expected_body(body, "up", 0.2, "left_arm")
    np.testing.assert_allclose(after["right_arm"].position, body["right_arm"].position)


def test_turn_rotates_parts_about_the_vertical_through_the_torso(person_body):
    body = person_body(x=0.7)
    r = make_request("turn_left", math.radians(90), "torso", body)
    exp = {e.part: e.expected for e in r.expectations}
    torso = body["torso"].position
    before = body["left_arm"].position - torso
    after = exp["left_arm"].position - torso
    np.testing.assert_allclose(after, [-before[1], before[0], before[2]], atol=1e-9)
    assert after[0] > 0.2  # the left arm, on the user's left (-y), swings round behind them (+x)
    np.testing.assert_allclose(exp["torso"].position, torso, atol=1e-12)
    assert quat_angle(exp["head"].quat, quat_from_yaw(math.radians(90))) < 1e-9
    assert expected_body(body, "turn_left", math.radians(90)).user_yaw == pytest.approx(math.radians(90))


def test_requests_chain_their_expectations(person_body):
    body = person_body(x=1.0, y=0.0)
    fwd, left = plan_interactions(body, (0.7, -0.2, 0.0))
    head_after_both = next(e for e in left.expectations if e.part == "head").expected.position
    np.testing.assert_allclose(head_after_both, body["head"].position + [-0.3, -0.2, 0.0], atol=1e-9)


def test_current_placement_comes_from_the_torso_unless_given(person_body):
    body = person_body(x=0.9, y=0.1, yaw=0.2)
    assert current_placement(body) == pytest.approx((0.9, 0.1, 0.2))
    (r,) = plan_interactions(body, (0.9, 0.1, 0.2), placement=(1.2, 0.1, 0.2))
    assert r.action == "forwards" and r.amount == pytest.approx(0.3)


def test_rebase_recomputes_expectations_where_the_user_is(person_body):
    body = person_body(x=1.0)
    r = make_request("left", 0.2, "torso", body)
    elsewhere = person_body(x=0.8)
    r2 = rebase_request(r, elsewhere)
    assert (r2.action, r2.amount, r2.text) == (r.action, r.amount, r.text)
    head = next(e for e in r2.expectations if e.part == "head").expected.position
    np.testing.assert_allclose(head, elsewhere["head"].position + [0, -0.2, 0], atol=1e-9)


def test_bad_targets_and_settings_are_rejected(person_body):
    body = person_body()
    with pytest.raises(InvalidInputError, match="target placement"):
        plan_interactions(body, (0.7, float("nan"), 0.0))
    with pytest.raises(InvalidInputError, match="3 finite"):
        plan_interactions(body, (0.7, 0.0))
    with pytest.raises(InvalidInputError):
        InteractionSettings(skip_m=0.0)
    with pytest.raises(InvalidInputError):
        InteractionSettings(tolerance=(0.1,) * 6)
