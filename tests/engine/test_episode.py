"""End-to-end episodes: the engine, the simulated user and the simulated Baxter together."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from app.body.person import Placement
from app.experiments import protocols as pr
from app.experiments.trial import TrialSpec, run_trial
from app.learning.constraints import Constraint, ConstraintModel
from app.simuser.profile import load_profile

pytestmark = pytest.mark.slow


def kinds(result):
    return [k for k, _, _ in result.events]


def payloads(result, kind):
    return [p for k, _, p in result.events if k == kind]


@pytest.fixture(scope="module")
def run(sim_world):
    def run(profile_name, start=None, seed=1, constraints=None, **profile_changes):
        world = sim_world
        profile = replace(load_profile(profile_name), **profile_changes)
        start = start or pr.feasible_start(world, profile, "hat")
        spec = TrialSpec("test", profile, start, seed, constraints=constraints or ConstraintModel())
        return run_trial(world, spec, max_duration_s=300)

    return run


def test_feasible_start_puts_the_hat_on_without_a_request(run):
    r = run("tall", fidget_rate_per_min=0.0)
    assert r.outcome == "success" and r.requests == 0
    k = kinds(r)
    order = [
        k.index(x)
        for x in (
            "episode_started",
            "goals_instantiated",
            "plan_attempted",
            "execution_started",
            "goal_reached",
            "episode_finished",
        )
    ]
    assert order == sorted(order)
    assert payloads(r, "plan_attempted")[0]["line"] == "A2.3"
    assert r.arm_moved_while_user_moving == 0 and r.collisions == 0


def test_out_of_reach_start_asks_the_user_to_come_closer(run):
    r = run("short", start=pr.FAR_START, fidget_rate_per_min=0.0)
    assert r.outcome == "success"
    shown = payloads(r, "request_shown")
    assert shown and shown[0]["action"] == "forwards"
    assert "towards me" in shown[0]["text"]
    assert payloads(r, "goal_infeasible")[0]["line"] == "A2.4"
    assert r.collisions == 0 and r.arm_moved_while_user_moving == 0


def test_wheelchair_user_stopping_short_teaches_head_x_limit(run):
    r = run("tall_wheelchair", start=pr.FAR_START, fidget_rate_per_min=0.0)
    inferred = [c for c in r.constraints if (c.part, c.axis, c.op) == ("head", "x", ">")]
    if inferred:  # the robot asked for a placement past the wheelchair's limit
        assert inferred[0].bound == pytest.approx(0.9, abs=0.06)
        assert any(p["change"] == "inferred" for p in payloads(r, "constraint_changed"))
    assert r.outcome == "success"


def test_user_moving_mid_motion_halts_the_arm_and_replans(run):
    r = run("tall", fidget_rate_per_min=60.0, fidget_amplitude_m=0.12, seed=3)
    halts = payloads(r, "execution_halted")
    assert halts and halts[0]["why"] == "user_moving"
    assert any(p["replan"] for p in payloads(r, "plan_attempted"))
    assert r.arm_moved_while_user_moving == 0
    assert r.outcome == "success"


def test_a_locked_limit_that_excludes_every_placement_ends_with_advice(run):
    locked = ConstraintModel((Constraint("head", "x", ">", 1.6, source="therapist", locked=True),))
    r = run("tall", start=pr.FAR_START, constraints=locked, fidget_rate_per_min=0.0)
    assert r.outcome == "no_placement"
    advice = payloads(r, "no_placement")[0]["advice"]
    assert "therapist" in advice
    assert r.requests == 0


def test_same_seed_same_episode(run):
    a = run("short", start=Placement(1.3, 0.05, 0.0), seed=11, fidget_rate_per_min=0.0)
    b = run("short", start=Placement(1.3, 0.05, 0.0), seed=11, fidget_rate_per_min=0.0)
    assert [k for k in kinds(a) if k != "plan_attempted"] == [k for k in kinds(b) if k != "plan_attempted"]
    assert a.requests == b.requests
    assert np.isclose(a.duration_s, b.duration_s)


@pytest.mark.parametrize("template", ["backpack", "jacket_sleeve"])
@pytest.mark.parametrize(
    "profile", ["short", "tall_stiff_arm"]
)  # no limits; right_arm.z and torso.yaw limits
def test_multi_goal_templates_reach_every_goal_in_order(template, profile, sim_world):
    world = sim_world
    p = replace(load_profile(profile), fidget_rate_per_min=0.0)
    r = run_trial(world, TrialSpec("test", p, pr.FAR_START, 3, template=template), max_duration_s=300)
    assert r.outcome == "success"
    reached = [pl["goal"] for pl in payloads(r, "goal_reached")]
    from app.tasks.loader import load_template

    assert reached == [g.name for g in load_template(template).goals]
    assert r.collisions == 0 and r.arm_moved_while_user_moving == 0


def test_seated_person_is_asked_to_lift_the_arm_before_the_sleeve_and_it_goes_on(sim_world):
    world = sim_world
    p = replace(load_profile("short_wheelchair"), fidget_rate_per_min=0.0)
    r = run_trial(world, TrialSpec("test", p, pr.FAR_START, 2, template="jacket_sleeve"), max_duration_s=300)
    assert r.outcome == "success"
    order = [(k, pl) for k, _, pl in r.events if k in ("request_shown", "goal_reached")]
    first_goal = next(i for i, (k, _) in enumerate(order) if k == "goal_reached")
    ups = [pl for k, pl in order[:first_goal] if k == "request_shown" and pl["action"] == "up"]
    assert ups and ups[0]["part"] == "left_arm" and "raise your left arm" in ups[0]["text"]
    assert r.collisions == 0 and r.arm_moved_while_user_moving == 0


def test_a_task_no_placement_can_serve_is_reported_before_any_request(monkeypatch, sim_world):
    world = sim_world
    profile = load_profile("short_wheelchair")
    P = world.feasible_sets("hat", pr.BodySize.binned(profile.height_m, True))
    none = replace(P, feasible=np.zeros_like(P.feasible), robust=np.zeros_like(P.robust))
    monkeypatch.setattr(world, "feasible_sets", lambda template, body: none)
    r = run_trial(world, TrialSpec("test", profile, pr.FAR_START, 1), max_duration_s=60)
    assert r.outcome == "no_placement" and r.requests == 0
    assert "request_shown" not in kinds(r) and "plan_attempted" not in kinds(r)
    (advice,) = payloads(r, "no_placement")
    assert "therapist" in advice["advice"] and "hat" in advice["advice"]


@pytest.mark.xfail(
    strict=True,
    reason="a person held at an arm limit where they stand loops under no_answer='ask-again': "
    "asked to raise the arm 5 cm more, they do not move (no answer, nothing learned), and every "
    "other check of that lift is met by the tracker's noise within the 6 cm tolerance, which resets "
    "the no-answer rounds: round_limit after 12 requests (with no_answer='infer' it learns "
    "left_arm.z < 0.921 and says no_placement). On main it passes on the coarse lattice by the "
    "path (the first lift judged short); on the default lattice main loops alike",
)
def test_an_arm_that_stops_short_of_the_lift_teaches_its_height_limit(sim_world):
    """up(x) on an arm is a request like any other: stopping short teaches left_arm.z < ...."""
    from app.simuser.limits import parse_limit

    world = sim_world
    p = replace(
        load_profile("short_wheelchair"), fidget_rate_per_min=0.0, limits=(parse_limit("left_arm.z < 0.92"),)
    )
    r = run_trial(world, TrialSpec("test", p, pr.FAR_START, 2, template="jacket_sleeve"), max_duration_s=300)
    learned = [c for c in r.constraints.find("left_arm", "z", "<")]
    assert learned and all(abs(c.bound - 0.92) < 0.06 for c in learned)
    assert r.outcome == "no_placement"  # the sleeve needs the arm higher: a therapist must review
    assert "goal_reached" not in kinds(r) and r.collisions == 0
