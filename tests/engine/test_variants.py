"""The paper's choices beside ours: failure handling (and, below, the settings that pick it)."""

from __future__ import annotations

import argparse
from dataclasses import replace
from functools import cache

import pytest

from app.body.person import Placement
from app.engine.episode import EpisodeSettings
from app.engine.variants import Variants
from app.errors import InvalidInputError
from app.experiments import protocols as pr
from app.experiments.options import plan_time_fields, resolve, variant_fields
from app.experiments.presets import AS_PAPER
from app.experiments.trial import TrialSpec, run_trial
from app.simuser.limits import parse_limit
from app.simuser.profile import load_profile

# Out of reach and to the side: the nearest reachable pose needs forwards, then left. The person
# cannot bring the head closer than x = 1.18, so the forwards request is always stopped short.
START = Placement(1.35, 0.3, 0.0)
LIMIT = "head.x > 1.18"


@pytest.fixture(scope="module")
def episode(sim_world):
    @cache
    def episode(failure_handling: str | None):
        profile = replace(
            load_profile("tall_wheelchair"), fidget_rate_per_min=0.0, limits=(parse_limit(LIMIT),)
        )
        variants = Variants() if failure_handling is None else Variants(failure_handling)
        return run_trial(
            sim_world, TrialSpec("test", profile, START, 1, variants=variants), max_duration_s=300
        )

    return episode


def after_first_failure(result) -> list[str]:
    """The kinds of the events that follow the first failed expectation, up to the next plan attempt."""
    kinds = [(k, p) for k, _, p in result.events]
    i = next(i for i, (k, p) in enumerate(kinds) if k == "expectation_checked" and not p["met"])
    out = []
    for k, _ in kinds[i + 1 :]:
        if k in ("constraint_changed", "phase_changed", "screen_shown"):  # bookkeeping, not actions
            continue
        out.append(k)
        if k == "plan_attempted":
            break
    return out


@pytest.mark.slow
def test_the_papers_handling_asks_for_a_new_pose_at_once_after_a_stop_short(episode):
    r = episode("reselect")
    seq = after_first_failure(r)
    assert seq[:2] == ["placement_chosen", "request_shown"], seq  # no arm tried where the user stopped
    learned = [c.text for c in r.constraints if (c.part, c.axis) == ("head", "x")]
    assert learned and r.outcome == "success"


@pytest.mark.slow
def test_by_default_the_robot_tries_the_arm_where_the_user_stopped(episode):
    r = episode(None)
    assert EpisodeSettings().variants.failure_handling == "replan"
    seq = after_first_failure(r)
    assert seq[:2] == ["goals_instantiated", "plan_attempted"], seq
    assert r.outcome == "success"


def test_unknown_failure_handling_is_refused_with_the_valid_ones():
    with pytest.raises(InvalidInputError, match="replan, reselect"):
        Variants("retry")


@pytest.mark.parametrize(
    ("policy", "given", "expected"),
    [
        ("paper", None, "reselect"),
        ("fewest-requests", None, "replan"),
        ("paper", "replan", "replan"),
        ("fewest-requests", "reselect", "reselect"),
    ],
)
def test_simulate_uses_the_papers_handling_with_the_papers_policy_unless_told(policy, given, expected):
    args = argparse.Namespace(policy=policy, failure_handling=given)
    assert variant_fields(args)["failure_handling"] == expected


@pytest.fixture(scope="module")
def case_a(sim_world):
    @cache
    def case_a(plan_time: str = "none", modelled_plan_s: float = 1.0, **profile_changes):
        world = sim_world
        profile = replace(load_profile("tall"), **{"fidget_rate_per_min": 0.0, **profile_changes})
        start = pr.feasible_start(world, profile, "hat")
        variants = Variants(plan_time=plan_time, modelled_plan_s=modelled_plan_s)
        return run_trial(world, TrialSpec("test", profile, start, 2, variants=variants), max_duration_s=300)

    return case_a


def event_t(result, kind: str) -> float:
    return next(t for k, t, _ in result.events if k == kind)


@pytest.mark.slow
def test_with_modelled_planning_time_the_robot_waits_for_its_plan_in_simulated_time(case_a):
    none, modelled = case_a(), case_a("modelled", 2.0)
    assert none.outcome == modelled.outcome == "success"
    wait = event_t(modelled, "execution_started") - event_t(modelled, "goals_instantiated")
    assert wait == pytest.approx(2.0, abs=1.5 / 30)  # to the next tracker frame
    assert event_t(none, "execution_started") == pytest.approx(event_t(none, "goals_instantiated"))
    assert modelled.duration_s - none.duration_s == pytest.approx(2.0, abs=0.2)


@pytest.mark.slow
def test_with_measured_planning_time_the_robot_waits_as_long_as_the_planner_took(case_a):
    r = case_a("measured")
    plan = next(p for k, _, p in r.events if k == "plan_attempted")
    wait = event_t(r, "plan_attempted") - event_t(r, "goals_instantiated")
    assert plan["timings_ms"]["total"] / 1e3 <= wait + 1e-9 <= plan["timings_ms"]["total"] / 1e3 + 1 / 30


@pytest.mark.slow
def test_a_halt_then_a_slow_plan_still_never_moves_the_arm_on_a_moving_user(case_a):
    r = case_a("modelled", 3.0, fidget_rate_per_min=60.0, fidget_amplitude_m=0.12)
    assert r.outcome == "success" and r.arm_moved_while_user_moving == 0 and r.collisions == 0
    halts = [t for k, t, _ in r.events if k == "execution_halted"]
    resumed = [t for k, t, _ in r.events if k == "execution_resumed"]
    assert halts and resumed
    for b in resumed:  # every re-plan was waited for: at least the planning time after its halt
        assert b - max(a for a in halts if a < b) >= 3.0 - 1e-6


def test_an_unknown_no_answer_handling_is_refused_naming_the_valid_ones():
    with pytest.raises(InvalidInputError, match="ask-again, infer"):
        Variants(no_answer="ignore")


def test_planning_time_settings_are_checked():
    with pytest.raises(InvalidInputError, match="none, measured, modelled"):
        Variants(plan_time="guessed")
    with pytest.raises(InvalidInputError, match="modelled plan time"):
        Variants(plan_time="modelled", modelled_plan_s=-1.0)
    assert plan_time_fields("2.5") == {"plan_time": "modelled", "modelled_plan_s": 2.5}
    assert plan_time_fields("measured") == {"plan_time": "measured"}
    with pytest.raises(InvalidInputError, match="none, measured or a number"):
        plan_time_fields("soon")


def choices(*argv: str):
    from app.cli import build_parser

    return resolve(build_parser().parse_args(["simulate", *argv]))


def test_as_paper_bundles_the_papers_choices_and_an_explicit_option_wins():
    c = choices("table1", "--as-paper")
    assert (c.preset, c.policy, c.taught) == ("as-paper", "paper", False)  # Table 1 starts untaught
    assert Variants(**c.variant_fields) == AS_PAPER.variants
    assert AS_PAPER.variants == Variants("reselect", "every-part", "modelled", 1.0, "infer")
    assert choices("learning", "--as-paper").taught is True  # section 4.2
    assert choices("learning", "--as-paper", "--no-taught").taught is False
    one_off = Variants(**choices("table1", "--as-paper", "--failure-handling", "replan").variant_fields)
    assert one_off == replace(AS_PAPER.variants, failure_handling="replan")
    no_wait = Variants(**choices("table1", "--as-paper", "--plan-time", "none").variant_fields)
    assert no_wait.plan_time == "none" and no_wait.inference_rule == "every-part"
    asked_again = Variants(**choices("table1", "--as-paper", "--no-answer", "ask-again").variant_fields)
    assert asked_again == replace(AS_PAPER.variants, no_answer="ask-again")
    assert Variants(**choices("tasks", "--no-answer", "infer").variant_fields).no_answer == "infer"
    ours = choices("table1")
    assert (ours.preset, ours.policy, ours.taught, Variants(**ours.variant_fields)) == (
        None,
        "fewest-requests",
        False,
        Variants(),
    )
