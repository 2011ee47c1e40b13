"""Cases C and D as the paper defines them: trials whose first pose the person cannot reach."""

from __future__ import annotations

from dataclasses import replace

import pytest

from app.experiments import protocols as pr
from app.experiments.case_definition import run_case, user_infeasible
from app.experiments.presets import AS_PAPER
from app.experiments.trial import TrialSpec, run_trial
from app.simuser.profile import load_profile

pytestmark = pytest.mark.slow


def spec(seed: int, first_pose: str = "user-infeasible", name: str = "tall_wheelchair") -> TrialSpec:
    profile = replace(load_profile(name), fidget_rate_per_min=0.0)
    return TrialSpec(
        "C", profile, pr.FAR_START, seed, "paper", variants=AS_PAPER.variants, first_pose=first_pose
    )


def first_placement(result) -> list[float]:
    return next(p["placement"] for k, _, p in result.events if k == "placement_chosen")


def test_a_pose_is_user_infeasible_when_the_head_would_cross_the_persons_limit(sim_world):
    s = spec(1)  # head.x > 0.9; seated, the head is above the placement
    assert user_infeasible(sim_world, s, (0.8, 0.0, 0.0))
    assert not user_infeasible(sim_world, s, (1.1, 0.0, 0.0))
    assert not user_infeasible(sim_world, spec(1, name="tall"), (0.8, 0.0, 0.0))  # no limits


def chose(events) -> bool:
    return any(e.kind == "placement_chosen" for e in events)


def test_a_stop_hook_ends_the_episode_in_the_tick_it_says_so(sim_world):
    r = run_trial(sim_world, spec(1), stop_if=chose)
    assert r.outcome == "aborted" and r.requests <= 1  # the first request goes up with the choice
    assert not any(k == "expectation_checked" for k, _, _ in r.events)


def test_case_c_as_defined_starts_with_a_request_the_person_cannot_fulfil(sim_world):
    world = sim_world
    reachable = (s for s in range(1, 40) if not user_infeasible(world, spec(s), first_placement_of(world, s)))
    seed = next(reachable)  # a seed whose first pose the person could reach: it is drawn again
    r = run_case(world, spec(seed))
    assert r.discarded_draws >= 1 and r.seed != seed
    assert user_infeasible(world, spec(r.seed), first_placement(r))
    first_round, poses = [], 0
    for k, _, p in r.events:
        poses += k == "placement_chosen"
        if poses > 1:
            break
        first_round.append((k, p))
    assert any(k == "expectation_checked" and not p["met"] for k, p in first_round)  # detected
    assert r.outcome == "success"
    as_drawn = run_case(world, spec(seed, first_pose="any"))
    assert as_drawn.discarded_draws == 0 and as_drawn.seed == seed


def first_placement_of(world, seed: int) -> list[float]:
    """The first pose the robot chooses with this seed (the episode stopped right there)."""
    return first_placement(run_trial(world, spec(seed), stop_if=chose))
