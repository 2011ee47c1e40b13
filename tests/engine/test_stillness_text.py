"""The operator's word when the person never looks still, and the per-user stillness tolerance in use."""

from __future__ import annotations

import pytest

from app.bench.stillness import noisy_profile
from app.clock import SimulatedClock
from app.engine.episode import Episode, EpisodeSettings
from app.engine.simulated_robot import SimulatedBaxter
from app.experiments import protocols as pr
from app.experiments.trial import TrialSpec, run_trial
from app.learning.constraints import ConstraintModel
from app.simuser.profile import load_profile
from app.simuser.user import SimulatedUser
from app.tasks.loader import load_template
from app.vision.pipeline import VisionPipeline

pytestmark = pytest.mark.slow


def noisy(mm: float):
    from dataclasses import replace

    return replace(noisy_profile(load_profile("tall_wheelchair"), mm / 1000), fidget_rate_per_min=0.0)


@pytest.fixture(scope="module")
def run(sim_world):
    def run(profile, still_m=None, seed=3):
        world = sim_world
        start = pr.feasible_start(world, profile, "hat")
        return run_trial(world, TrialSpec("test", profile, start, seed, still_m=still_m), max_duration_s=300)

    return run


def events(result, kind):
    return [(t, p) for k, t, p in result.events if k == kind]


def test_a_too_tight_tolerance_for_the_tracker_is_explained_then_ends_the_episode_early(run):
    r = run(noisy(12), still_m=0.012)  # noise alone spreads the person wider than 12 mm
    ((t_msg, msg),) = events(r, "stillness_wait")
    assert 10.0 <= t_msg <= 12.0  # 10 s of waiting (the noise floor is measured during them)
    assert msg["too_noisy"] and msg["tolerance_mm"] == 12.0 and 9 <= msg["noise_mm"] <= 16
    assert msg["text"].startswith("The person has not looked still for 10 s: tracker noise ")
    assert "the stillness tolerance is 12 mm: check the tracker's distance and lighting" in msg["text"]
    assert r.outcome == "not_still" and r.duration_s == pytest.approx(60.0, abs=1.0)  # not time_limit
    assert "tracker noise" in events(r, "episode_finished")[0][1]["message"]
    assert not events(r, "execution_started") and r.arm_moved_while_user_moving == 0


def test_the_users_tolerance_is_the_one_the_engine_uses(run):
    r = run(noisy(12), still_m=0.04)  # a therapist's setting for this person
    assert r.outcome == "success" and not events(r, "stillness_wait")
    assert r.arm_moved_while_user_moving == 0 and r.collisions == 0


def _hat_behind_a_12_mm_tracker(world, settings: EpisodeSettings):
    """(episode, clock, vision): the hat for a person behind a 12 mm tracker, on a fresh vision stream."""
    profile = noisy(12)
    clock = SimulatedClock()
    user = SimulatedUser(
        profile, world.camera, seed=4, clock=clock, start=pr.feasible_start(world, profile, "hat")
    )
    vision = VisionPipeline(world.camera)
    episode = Episode(
        load_template("hat"),
        user,
        SimulatedBaxter(world.baxter),
        world.planner,
        vision,
        world.feasible_sets,
        ConstraintModel(),
        settings,
    )
    return episode, clock, vision


def test_the_operator_can_end_the_episode_after_the_message(sim_world):
    episode, clock, _ = _hat_behind_a_12_mm_tracker(sim_world, EpisodeSettings(still_m=0.012))
    while not any(e.kind == "stillness_wait" for e in episode.events):
        clock.advance(1 / 30)
        episode.tick(clock.now())
        assert clock.now() < 30.0
    episode.command("aborted")  # the operator reads the message and ends it
    assert episode.done and episode.outcome == "aborted"


def test_the_console_shows_the_message_in_large_type():
    from types import SimpleNamespace

    from app.engine import events as ev
    from app.snapshot import Snapshot, reduce
    from app.ui.widgets.text import describe_event, status_markdown

    text = (
        "The person has not looked still for 10 s: tracker noise 16 mm, the stillness tolerance is 12 mm: ..."
    )
    e = ev.StillnessWait(
        10.0, "A1.3", waited_s=10.0, noise_mm=16.0, tolerance_mm=12.0, too_noisy=True, text=text
    )
    s = reduce(Snapshot(), e)
    state = SimpleNamespace(snapshot=s, status="", profile="tall", task="hat", policy="paper",
                            episode_id=None, storage_warning="")  # fmt: skip
    assert status_markdown(state).startswith(f"## ⚠ {text}")
    assert describe_event(e).endswith(f"operator: {text}")
    assert ev.event_from_payload(e.kind, e.to_payload()) == e  # stored and replayed alike


def test_the_sessions_first_episode_behind_a_12_mm_tracker_starts_the_arm_within_3_s(sim_world):
    # a fresh vision stream: no floor carried from an earlier episode
    episode, clock, vision = _hat_behind_a_12_mm_tracker(sim_world, EpisodeSettings())
    while not any(e.kind == "execution_started" for e in episode.events):
        clock.advance(1 / 30)
        episode.tick(clock.now())
        assert clock.now() < 3.0, [e.kind for e in episode.events]  # the last session's: ~8 s
    assert not vision.stillness.measured  # before the floor is measured (8 s): the prior, scaled
