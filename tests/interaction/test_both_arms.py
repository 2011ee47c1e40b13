"""Both arms lifted in one request ("Please raise both arms 15 cm"), each arm judged on its own."""

from __future__ import annotations

import dataclasses

import pytest

from app.body.person import PersonModel, Placement
from app.clock import SimulatedClock
from app.errors import InvalidInputError
from app.expectation import verify_expectation
from app.interaction.both_arms import join_arms
from app.interaction.planner import make_request, plan_interactions
from app.learning.constraints import ConstraintModel
from app.requests import RepositioningRequest
from app.simuser.profile import load_profile
from app.simuser.user import SimulatedUser
from app.skeleton import SkeletonFrame
from app.tasks.loader import load_template
from app.vision.body_parts import body_state
from app.vision.camera import load_camera

AT = Placement(1.1, 0.0, 0.0)


def seated_backpack_bodies(height_m: float = 1.62):
    """A seated person's body resting, with both arms lifted as the backpack wants, and with one."""
    person = PersonModel(height_m, seated=True)
    arms = load_template("backpack").posture(True)
    left, right = arms["left_arm"], arms["right_arm"]
    rest = body_state(SkeletonFrame(0.0, person.skeleton(AT)))
    both = body_state(SkeletonFrame(0.0, person.skeleton(AT, left, right)))
    only_left = body_state(SkeletonFrame(0.0, person.skeleton(AT, left, None)))
    return rest, both, only_left


def test_the_seated_backpack_asks_both_arms_in_one_request():
    rest, both, only_left = seated_backpack_bodies()
    z = {p: both.value(p, "z") for p in ("left_arm", "right_arm")}
    (req,) = plan_interactions(rest, (AT.x, AT.y, AT.yaw), z_targets=z)
    assert (req.action, req.parts) == ("up", ("left_arm", "right_arm"))
    assert req.text == "Please raise both arms 15 cm"
    assert [e.part for e in req.expectations] == ["left_arm", "right_arm"]
    assert verify_expectation(req.expectations, both).met
    short = verify_expectation(req.expectations, only_left)
    assert not short.met and short.failed_parts() == ["right_arm"]  # the right arm stayed down


def test_a_walk_then_both_arms_is_two_requests_not_three():
    rest, both, _ = seated_backpack_bodies()
    z = {p: both.value(p, "z") for p in ("left_arm", "right_arm")}
    reqs = plan_interactions(rest, (AT.x - 0.3, AT.y, AT.yaw), z_targets=z)
    both_arms = ("up", ("left_arm", "right_arm"))
    assert [(r.action, r.parts) for r in reqs] == [("forwards", ("torso",)), both_arms]


def test_arms_going_different_ways_or_by_unlike_amounts_stay_two_requests():
    up, down = ("up", 0.15, "left_arm", ()), ("down", 0.15, "right_arm", ())
    assert join_arms([up, down], 0.05) == [up, down]
    far = ("up", 0.30, "right_arm", ())
    assert join_arms([up, far], 0.05) == [up, far]  # 15 and 30 cm: the screen must say each
    assert join_arms([up, ("up", 0.17, "right_arm", ())], 0.05) == [("up", 0.16, "left_arm", ("right_arm",))]


def test_a_request_names_distinct_parts_and_the_torso_alone():
    with pytest.raises(InvalidInputError, match="distinct parts"):
        RepositioningRequest("up", 0.1, "left_arm", (), "x", ("left_arm",))
    with pytest.raises(InvalidInputError, match="torso alone"):
        RepositioningRequest("forwards", 0.1, "torso", (), "x", ("left_arm",))


def test_a_stiff_arm_falls_short_alone_and_only_it_learns_a_limit():
    """Both arms asked up 35 cm; the right cannot pass 1.4 m: the left goes all the way, the right
    stops at its limit, and the constraint learned is on the right arm's height only."""
    base = load_profile("tall_stiff_arm")  # right_arm.z < 1.4
    profile = dataclasses.replace(base, fidget_rate_per_min=0.0, dropout_probability=0.0, accuracy_sd=0.0)
    profile = dataclasses.replace(profile, compliance=1.0)
    clock = SimulatedClock()
    user = SimulatedUser(profile, load_camera(), seed=1, clock=clock, start=Placement(1.2, 0.0, 0.0))
    before = user.ground_truth().body_state()
    req = make_request("up", 0.35, "left_arm", before, also_parts=("right_arm",))
    assert req.text == "Please raise both arms 35 cm"
    user.show_request(req)
    clock.advance(12.0)
    after = user.ground_truth().body_state()
    assert after.value("left_arm", "z") - before.value("left_arm", "z") == pytest.approx(0.35, abs=0.02)
    assert after.value("right_arm", "z") == pytest.approx(1.4, abs=0.01)
    resp = user.responses[-1]
    assert resp.stopped_short and resp.stop.blocked_by == "right_arm.z < 1.4"
    result = verify_expectation(req.expectations, after)
    assert result.failed_parts() == ["right_arm"]
    model, changes = ConstraintModel().infer(req, result, after)
    (c,) = model.constraints
    assert (c.part, c.axis, c.op) == ("right_arm", "z", "<") and c.bound == pytest.approx(1.4, abs=0.01)
    assert c.confidence(1.0) == 1.0 and [ch.kind for ch in changes] == ["inferred"]
    again, _ = model.infer(req, result, after)  # asked again, stopped at the same height: Ns counts
    (c2,) = again.constraints
    assert (c2.ns, c2.nf, c2.confidence(1.0)) == (c.ns + 1, 0, 1.0)
