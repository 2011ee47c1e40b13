"""The paper's choices beside ours: failure handling (and, below, the settings that pick it)."""

from __future__ import annotations

import argparse
from dataclasses import replace
from functools import cache

import pytest
from _sim import sim_world

from app.body.person import Placement
from app.engine.episode import EpisodeSettings
from app.engine.variants import Variants
from app.errors import InvalidInputError
from app.experiments.options import variant_fields
from app.experiments.trial import TrialSpec, run_trial
from app.simuser.limits import parse_limit
from app.simuser.profile import load_profile

# Out of reach and to the side: the nearest reachable pose needs forwards, then left. The person
# cannot bring the head closer than x = 1.18, so the forwards request is always stopped short.
START = Placement(1.35, 0.3, 0.0)
LIMIT = "head.x > 1.18"


@cache
def episode(failure_handling: str | None):
    profile = replace(load_profile("tall_wheelchair"), fidget_rate_per_min=0.0, limits=(parse_limit(LIMIT),))
    variants = Variants() if failure_handling is None else Variants(failure_handling)
    return run_trial(sim_world(), TrialSpec("test", profile, START, 1, variants=variants), max_duration_s=300)


def after_first_failure(result) -> list[str]:
    """The kinds of the events that follow the first failed expectation, up to the next plan attempt."""
    kinds = [(k, p) for k, _, p in result.events]
    i = next(i for i, (k, p) in enumerate(kinds) if k == "expectation_checked" and not p["met"])
    out = []
    for k, _ in kinds[i + 1 :]:
        if k == "constraint_changed":
            continue
        out.append(k)
        if k == "plan_attempted":
            break
    return out


@pytest.mark.slow
def test_the_papers_handling_asks_for_a_new_pose_at_once_after_a_stop_short():
    r = episode("reselect")
    seq = after_first_failure(r)
    assert seq[:2] == ["placement_chosen", "request_shown"], seq  # no arm tried where the user stopped
    learned = [c.text for c in r.constraints if (c.part, c.axis) == ("head", "x")]
    assert learned and r.outcome == "success"


@pytest.mark.slow
def test_by_default_the_robot_tries_the_arm_where_the_user_stopped():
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
