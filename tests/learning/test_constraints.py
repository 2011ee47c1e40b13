"""Constraint rules of DESIGN section 3, one by one."""

from __future__ import annotations

from typing import Any, cast

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from app.errors import InvalidInputError, UnknownNameError
from app.interaction.planner import expected_body, make_request
from app.learning.constraints import Constraint, ConstraintModel, op_of_action

ALL = ("head", "torso", "left_arm", "right_arm")


@pytest.fixture(scope="module")
def stopped_short(person_body):
    def stopped_short(action, amount, fraction, part="torso", start=None):
        """A request and the body where the user stopped after ``fraction`` of it."""
        start = start or person_body(x=1.2)
        req = make_request(action, amount, part, start)
        return req, expected_body(start, action, amount * fraction, part)

    return stopped_short


# ---------------------------------------------------------------- the value itself
def test_confidence_is_initial_without_evidence_then_ns_over_total():
    c = Constraint("head", "x", ">", 0.9)
    assert c.confidence() == 1.0 and c.confidence(0.7) == 0.7
    assert c.replace(ns=3, nf=1).confidence(0.2) == 0.75
    assert c.replace(nf=2).confidence() == 0.0
    assert Constraint("head", "x", ">", 0.9).confidence(initial=1.5) == 1.0  # clamped into [0, 1]


def test_text_and_parse_round_trip_in_the_papers_notation():
    c = Constraint.parse("head.x > 0.9", source="therapist", locked=True, note="wheelchair")
    assert (c.part, c.axis, c.op, c.bound, c.source, c.locked) == ("head", "x", ">", 0.9, "therapist", True)
    assert c.text == "head.x > 0.900"
    assert Constraint.parse(c.text).bound == pytest.approx(0.9)
    assert Constraint.parse("torso.yaw<-0.35").op == "<"


@pytest.mark.parametrize("bad", ["head.x >= 0.9", "head x > 0.9", "head.x > ", "head.x > abc"])
def test_unreadable_constraint_text_says_how_to_write_one(bad):
    with pytest.raises(InvalidInputError, match="part.axis > bound"):
        Constraint.parse(bad)


def test_unknown_part_or_axis_lists_the_valid_ones():
    with pytest.raises(UnknownNameError, match="left_arm"):
        Constraint.parse("knee.x > 0.9")
    with pytest.raises(UnknownNameError, match="yaw"):
        Constraint("head", "pitch", ">", 0.1)
    with pytest.raises(InvalidInputError):
        Constraint("head", "x", cast(Any, ">="), 0.1)
    with pytest.raises(InvalidInputError):
        Constraint("head", "x", ">", float("nan"))


def test_allows_includes_the_bound_and_follows_the_op():
    gt = Constraint("head", "x", ">", 0.9)
    lt = Constraint("head", "y", "<", 0.2)
    assert gt.allows(0.9) and gt.allows(1.3) and not gt.allows(0.89)
    assert lt.allows(0.2) and lt.allows(-1.0) and not lt.allows(0.21)
    np.testing.assert_array_equal(gt.allows_many(np.array([0.5, 0.9, 1.0])), [False, True, True])


def test_yaw_is_compared_plainly_in_minus_pi_to_pi():
    c = Constraint("torso", "yaw", "<", 0.5)  # cannot turn further left than 0.5 rad
    assert c.allows(-3.0) and c.allows(0.5) and not c.allows(0.6)


# ---------------------------------------------------------------- inferred
@pytest.mark.parametrize(
    ("action", "axis", "op"),
    [
        ("forwards", "x", ">"),
        ("backwards", "x", "<"),
        ("left", "y", ">"),
        ("right", "y", "<"),
        ("up", "z", "<"),
        ("down", "z", ">"),
        ("turn_left", "yaw", "<"),
        ("turn_right", "yaw", ">"),
    ],
)
def test_stopping_short_infers_the_actions_inequality_at_the_stop(action, axis, op, stopped_short):
    amount = 0.6 if action.startswith("turn") else 0.3
    req, stop = stopped_short(action, amount, 0.3)
    model, changes = ConstraintModel().infer(req, None, stop)
    assert op_of_action(action) == op
    assert {c.part for c in model} == set(ALL)  # the torso request moves every part, all fell short
    for c in model:
        assert (c.axis, c.op, c.source, c.locked, c.ns, c.nf) == (axis, op, "learned", False, 0, 0)
        assert c.bound == pytest.approx(stop.value(c.part, axis))
        assert c.confidence(0.8) == 0.8  # the configurable initial confidence
    assert [ch.kind for ch in changes] == ["inferred"] * 4 and all(ch.before is None for ch in changes)


def test_wheelchair_user_stopped_at_0_9_gives_head_x_above_0_9(moved, person_body):
    start = person_body(x=1.2)
    req = make_request("forwards", 0.5, "torso", start)
    stop = moved(start, dx=0.9 - start["head"].position[0])  # the chair stops the head at 0.9 m
    model, _ = ConstraintModel().infer(req, None, stop)
    (head,) = model.find("head", "x")
    assert head.text == "head.x > 0.900"
    assert not head.allows(0.85)


def test_arm_request_infers_only_for_that_arm(stopped_short):
    req, stop = stopped_short("up", 0.3, 0.2, part="left_arm")
    model, _ = ConstraintModel().infer(req, None, stop)
    assert [(c.part, c.axis, c.op) for c in model] == [("left_arm", "z", "<")]


def test_only_parts_that_fell_short_on_the_axis_learn(moved, person_body):
    start = person_body(x=1.2)
    req = make_request("forwards", 0.3, "torso", start)
    stop = moved(moved(start, dx=-0.3), dx=0.2, parts=("head",))  # head held back 20 cm, rest arrived
    model, _ = ConstraintModel().infer(req, None, stop)
    assert [c.part for c in model] == ["head"]


def test_no_inference_when_within_tolerance_or_when_the_miss_is_on_another_axis(moved, person_body):
    start = person_body(x=1.2)
    req = make_request("forwards", 0.3, "torso", start)
    near = moved(start, dx=-0.27)  # 3 cm short: within the 6 cm tolerance
    assert len(ConstraintModel().infer(req, None, near)[0]) == 0
    sideways = moved(start, dx=-0.3, dy=0.2)  # arrived on x, drifted on y
    assert len(ConstraintModel().infer(req, None, sideways)[0]) == 0


def test_the_papers_rule_teaches_every_part_of_the_request_where_it_stopped(
    moved, person_body, stopped_short
):
    start = person_body(x=1.2)
    req = make_request("forwards", 0.3, "torso", start)
    stop = moved(moved(start, dx=-0.3), dx=0.2, parts=("head",))  # only the head held back
    model, changes = ConstraintModel().infer(req, None, stop, rule="every-part")
    assert sorted(c.part for c in model) == sorted(ALL)  # "for each body part b in B"
    for c in model:
        assert (c.axis, c.op) == ("x", ">") and c.bound == pytest.approx(stop.value(c.part, "x"))
    assert all(ch.kind == "inferred" for ch in changes)
    sideways = moved(start, dx=-0.3, dy=0.2)  # the miss was on y: the paper still learns on x
    assert len(ConstraintModel().infer(req, None, sideways, rule="every-part")[0]) == 4
    arm, arm_stop = stopped_short("up", 0.3, 0.2, part="left_arm")  # an arm request moves only the arm
    assert [c.part for c in ConstraintModel().infer(arm, None, arm_stop, rule="every-part")[0]] == [
        "left_arm"
    ]


def test_unknown_inference_rule_lists_the_valid_ones(stopped_short):
    req, stop = stopped_short("forwards", 0.3, 0.0)
    with pytest.raises(InvalidInputError, match="shortfall, every-part"):
        ConstraintModel().infer(req, None, stop, rule=cast(Any, "all"))


def test_parts_the_vision_reports_as_met_are_skipped(stopped_short):
    class Met:
        met = True

    class Result:
        parts = {"head": Met()}

    req, stop = stopped_short("forwards", 0.3, 0.0)
    model, _ = ConstraintModel().infer(req, Result(), stop)
    assert "head" not in {c.part for c in model} and len(model) == 3


def test_infer_needs_the_body(stopped_short):
    req, _ = stopped_short("forwards", 0.3, 0.0)
    with pytest.raises(InvalidInputError, match="body"):
        ConstraintModel().infer(req, None, None)


# ---------------------------------------------------------------- updated, not duplicated
def test_existing_constraint_is_updated_not_duplicated_and_counts_ns(stopped_short):
    req, stop = stopped_short("forwards", 0.4, 0.5)
    model, _ = ConstraintModel().infer(req, None, stop)
    head = model.find("head", "x", ">")[0]
    req2, stop2 = stopped_short("forwards", 0.4, 0.25)  # stops earlier this time
    model2, changes = model.infer(req2, None, stop2)
    (head2,) = model2.find("head", "x", ">")
    assert len(model2) == len(model) == 4
    assert head2.uid == head.uid and head2.ns == 1 and head2.nf == 0
    assert head2.bound == pytest.approx(stop2.value("head", "x"))
    assert head2.version == head.version + 1  # the bound moved
    assert {ch.kind for ch in changes} == {"updated"}


def test_stopping_at_the_same_bound_only_counts(stopped_short):
    c = Constraint("head", "x", ">", 0.0)
    req, stop = stopped_short("forwards", 0.4, 0.5)
    c = c.replace(bound=stop.value("head", "x"))
    model, changes = ConstraintModel((c,)).infer(req, None, stop)
    head = model.find("head", "x")[0]
    assert (head.ns, head.version, head.bound) == (1, c.version, c.bound)
    assert [ch.kind for ch in changes if ch.after.part == "head"] == ["confidence_changed"]


def test_opposite_inequality_is_a_separate_constraint(stopped_short):
    far = Constraint("head", "x", "<", 2.0)
    req, stop = stopped_short("forwards", 0.4, 0.5)
    model, _ = ConstraintModel((far,)).infer(req, None, stop)
    assert {c.op for c in model.find("head", "x")} == {"<", ">"}
    assert model.by_uid(far.uid) == far


def test_stopping_beyond_an_unrelaxed_bound_relaxes_and_counts_both(stopped_short):
    req, stop = stopped_short("forwards", 0.4, 0.75)
    strict = Constraint("head", "x", ">", stop.value("head", "x") + 0.2)
    model, changes = ConstraintModel((strict,)).infer(req, None, stop)
    head = model.by_uid(strict.uid)
    assert head.bound == pytest.approx(stop.value("head", "x")) and (head.ns, head.nf) == (1, 1)
    assert [ch.kind for ch in changes if ch.after.uid == strict.uid] == ["relaxed"]


# ---------------------------------------------------------------- relaxed
def test_entering_forbidden_space_relaxes_to_the_current_value(person_body):
    body = person_body(x=0.8)
    c = Constraint("head", "x", ">", 0.9, ns=2)
    model, changes = ConstraintModel((c,)).relax(body, margin_m=0.03)
    new = model.by_uid(c.uid)
    assert new.bound == pytest.approx(0.8) and (new.ns, new.nf) == (2, 1)
    assert new.confidence() == pytest.approx(2 / 3)
    assert changes[0].kind == "relaxed" and changes[0].before == c and "beyond" in changes[0].reason


def test_noise_within_the_margin_is_not_passing(person_body):
    body = person_body(x=0.88)
    c = Constraint("head", "x", ">", 0.9)
    model, changes = ConstraintModel((c,)).relax(body, margin_m=0.03)
    assert changes == [] and model.by_uid(c.uid) == c


def test_relax_is_idempotent_for_learned_constraints(person_body):
    body = person_body(x=0.8)
    model, _ = ConstraintModel((Constraint("head", "x", ">", 0.9),)).relax(body)
    again, changes = model.relax(body)
    assert changes == [] and again == model


# ---------------------------------------------------------------- locked
def test_locked_constraint_keeps_its_bound_but_counts(person_body):
    lock = Constraint("head", "x", ">", 0.9, source="therapist", locked=True, note="wheelchair")
    model, changes = ConstraintModel((lock,)).relax(person_body(x=0.7))
    kept = model.by_uid(lock.uid)
    assert (kept.bound, kept.note, kept.locked, kept.nf, kept.version) == (0.9, "wheelchair", True, 1, 1)
    assert changes[0].kind == "confidence_changed" and "locked" in changes[0].reason
    again, more = model.relax(person_body(x=0.72))  # still beyond at the next stop: the same passing
    assert more == [] and again.by_uid(lock.uid).nf == 1
    back, _ = again.relax(person_body(x=1.0))  # back on the allowed side, then beyond again
    model3, more = back.relax(person_body(x=0.7))
    assert model3.by_uid(lock.uid).nf == 2 and len(more) == 1


def test_stop_at_a_locked_bound_counts_ns_without_a_duplicate(stopped_short):
    req, stop = stopped_short("forwards", 0.5, 0.5)
    lock = Constraint("head", "x", ">", stop.value("head", "x") - 0.01, locked=True, source="therapist")
    model, _ = ConstraintModel((lock,)).infer(req, None, stop)
    assert len(model.find("head", "x")) == 1
    assert model.by_uid(lock.uid).ns == 1 and model.by_uid(lock.uid).bound == lock.bound


def test_stop_well_inside_a_locked_bound_infers_a_learned_one_beside_it(stopped_short):
    req, stop = stopped_short("forwards", 0.5, 0.2)
    lock = Constraint("head", "x", ">", 0.5, locked=True, source="therapist")
    model, _ = ConstraintModel((lock,)).infer(req, None, stop)
    heads = model.find("head", "x", ">")
    assert len(heads) == 2 and model.by_uid(lock.uid).bound == 0.5
    learned = next(c for c in heads if not c.locked)
    assert learned.bound == pytest.approx(stop.value("head", "x"))


# ---------------------------------------------------------------- active
def test_active_draws_with_confidence_and_locked_is_always_active():
    sure = Constraint("head", "x", ">", 0.9, ns=5)
    failed = Constraint("head", "y", ">", -0.2, nf=3)
    half = Constraint("torso", "x", ">", 0.8, ns=1, nf=1)
    lock = Constraint("torso", "y", "<", 0.3, nf=9, locked=True, source="therapist")
    model = ConstraintModel((sure, failed, half, lock))
    rng = np.random.default_rng(7)
    counts = {c.uid: 0 for c in model}
    for _ in range(2000):
        for c in model.active(rng):
            counts[c.uid] += 1
    assert counts[sure.uid] == 2000 and counts[lock.uid] == 2000 and counts[failed.uid] == 0
    assert 900 < counts[half.uid] < 1100


def test_active_is_reproducible_with_a_seed_and_uses_initial_confidence():
    model = ConstraintModel(tuple(Constraint("head", "x", ">", 0.9 + i / 100) for i in range(20)))
    a = model.active(np.random.default_rng(3), initial_confidence=0.5)
    b = model.active(np.random.default_rng(3), initial_confidence=0.5)
    assert a == b and 0 < len(a) < 20
    assert len(model.active(np.random.default_rng(3), initial_confidence=1.0)) == 20


# ---------------------------------------------------------------- properties
values = st.floats(-3.0, 3.0, allow_nan=False)


@given(op=st.sampled_from([">", "<"]), axis=st.sampled_from(["x", "y", "z", "yaw"]), bound=values, v=values)
def test_relaxing_never_makes_a_constraint_stricter(moved, person_body, op, axis, bound, v):
    c = Constraint("torso", axis, op, bound)
    body = person_body(x=0.0)
    shift = v - body.value("torso", axis) if axis != "yaw" else 0.0
    if axis == "yaw":
        body = (
            expected_body(body, "turn_left", abs(v) + 1e-9)
            if v > 0
            else expected_body(body, "turn_right", -v)
        )
    else:
        body = moved(body, **{f"d{axis}": shift})
    model, _ = ConstraintModel((c,)).relax(body)
    new = model.by_uid(c.uid)
    probe = np.linspace(-3.0, 3.0, 121)
    assert np.all(new.allows_many(probe) >= c.allows_many(probe))  # every allowed value stays allowed
    v_now = body.value("torso", axis)
    assert new.slack(v_now) >= -(0.06 if axis == "yaw" else 0.03)  # allowed, or within the noise margin


@settings(max_examples=60, deadline=None)
@given(
    st.lists(
        st.tuples(st.sampled_from(["forwards", "backwards", "left", "up"]), st.floats(0.0, 1.2)), max_size=8
    )
)
def test_confidence_stays_in_0_1_through_any_history(person_body, steps):
    model = ConstraintModel()
    start = person_body(x=1.0)
    for action, fraction in steps:
        req = make_request(action, 0.3, "torso", start)
        stop = expected_body(start, action, 0.3 * fraction)
        model, _ = model.relax(stop)
        model, _ = model.infer(req, None, stop)
        for c in model:
            assert 0.0 <= c.confidence() <= 1.0 and 0.0 <= c.confidence(0.3) <= 1.0
            assert c.ns >= 0 and c.nf >= 0
    assert len({c.key for c in model if not c.locked}) == len([c for c in model if not c.locked])


def test_changes_serialise_for_events_and_the_audit_log(stopped_short):
    req, stop = stopped_short("forwards", 0.3, 0.0)
    _, changes = ConstraintModel().infer(req, None, stop)
    p = changes[0].to_payload()
    assert p["kind"] == "inferred" and p["before"] is None
    assert Constraint.from_dict(p["after"]) == changes[0].after
    assert changes[0].text == changes[0].after.text


# ---------------------------------------------------------------- therapists' work
@settings(max_examples=60, deadline=None)
@given(
    st.lists(
        st.tuples(
            st.sampled_from(["forwards", "backwards", "left", "right", "up", "down"]), st.floats(0.0, 1.5)
        ),
        min_size=1,
        max_size=8,
    ),
    st.floats(0.6, 1.3),
)
def test_no_episode_ever_changes_a_locked_constraint(person_body, steps, bound):
    locked = Constraint("torso", "x", ">", bound, source="therapist", locked=True, note="chair", conf0=0.4)
    model = ConstraintModel((locked,))
    start = person_body(x=1.0)
    for action, fraction in steps:
        stop = expected_body(start, action, 0.3 * fraction)
        model, changes = model.learn(make_request(action, 0.3, "torso", start), None, stop)
        now = model.by_uid(locked.uid)
        kept = ("part", "axis", "op", "bound", "locked", "note", "conf0", "version", "source")
        assert all(getattr(now, k) == getattr(locked, k) for k in kept)
        assert all(ch.kind == "confidence_changed" for ch in changes if ch.after.uid == locked.uid)


def test_a_therapists_limit_starts_at_the_confidence_the_therapist_gives():
    c = Constraint.parse("head.x > 0.9", source="therapist", conf0=0.25)
    assert c.confidence() == 0.25 and c.confidence(initial=1.0) == 0.25
    assert Constraint.parse("head.x > 0.9").confidence(0.6) == 0.6  # a learned one: the engine's initial
    assert c.replace(ns=3, nf=1).confidence() == 0.75  # then the evidence: Ns / (Ns + Nf)
    rng = np.random.default_rng(1)
    drawn = [len(ConstraintModel((c,)).active(rng, initial_confidence=1.0)) for _ in range(2000)]
    assert 0.2 < np.mean(drawn) < 0.3  # active with the therapist's confidence, not the initial 1.0
    with pytest.raises(InvalidInputError, match=r"starting confidence must be in \[0, 1\]"):
        c.replace(conf0=1.5)
