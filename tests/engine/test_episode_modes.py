"""Operator modes (step, pause, abort) and a tracker lost while the arm moves."""

from __future__ import annotations

from dataclasses import replace

import pytest

from app.clock import SimulatedClock
from app.engine.episode import Episode, EpisodeSettings, Phase
from app.engine.simulated_robot import SimulatedBaxter
from app.errors import UnknownNameError
from app.experiments import protocols as pr
from app.learning.constraints import ConstraintModel
from app.simuser.profile import load_profile
from app.simuser.user import SimulatedUser
from app.tasks.loader import load_template
from app.vision.pipeline import VisionPipeline

pytestmark = pytest.mark.slow


class BlindSpot:
    """The simulated user's side, but the tracker sees nothing for ``gap_s`` once the arm moves."""

    def __init__(self, user: SimulatedUser, gap_s: float):
        self.user, self.gap_s = user, gap_s
        self.lost_at: float | None = None

    def show(self, request, text):
        self.user.show(request, text)

    def robot_state(self, moving, grippers):
        if moving and self.lost_at is None:
            self.lost_at = self.user.clock.now() + 0.3
        self.user.robot_state(moving, grippers)

    def frames_until(self, t):
        frames = self.user.frames_until(t)
        if self.lost_at is None:
            return frames
        return [f for f in frames if not (self.lost_at <= f["t"] < self.lost_at + self.gap_s)]

    def occupancy_grid(self, frame):
        return self.user.occupancy_grid(frame)


@pytest.fixture(scope="module")
def make_episode(sim_world):
    def make_episode(user_side_factory=None, **settings):
        world = sim_world
        profile = replace(load_profile("tall"), fidget_rate_per_min=0.0)
        clock = SimulatedClock()
        user = SimulatedUser(
            profile, world.camera, seed=2, clock=clock, start=pr.feasible_start(world, profile, "hat")
        )
        side = user_side_factory(user) if user_side_factory else user
        robot = SimulatedBaxter(world.baxter)
        episode = Episode(
            load_template("hat"),
            side,
            robot,
            world.planner,
            VisionPipeline(world.camera),
            world.feasible_sets,
            ConstraintModel(),
            EpisodeSettings(**settings),
        )
        return episode, clock, robot

    return make_episode


def advance(episode, clock, seconds):
    for _ in range(int(seconds * 30)):
        clock.advance(1 / 30)
        episode.tick(clock.now())


def test_tracker_lost_mid_motion_halts_then_replans_when_back(make_episode):
    episode, clock, robot = make_episode(lambda u: BlindSpot(u, gap_s=1.0))
    advance(episode, clock, 60)
    kinds = [e.kind for e in episode.events]
    assert "tracker_lost" in kinds and "tracker_back" in kinds
    halt = next(e for e in episode.events if e.kind == "execution_halted")
    assert halt.why == "tracker_lost"
    lost = next(e for e in episode.events if e.kind == "tracker_lost")
    assert halt.t == pytest.approx(lost.t)
    assert kinds.index("tracker_back") < len(kinds) - 1
    assert episode.outcome == "success"


def test_step_mode_runs_one_algorithm_line_per_step(make_episode):
    episode, clock, robot = make_episode()
    episode.command("step")
    advance(episode, clock, 10)  # the noise floor is measured in 8 s, then settle_s
    assert episode.phase is Phase.WAIT_STILL  # nothing runs without a step
    episode.step_once()
    advance(episode, clock, 0.1)
    assert episode.phase is Phase.INSTANTIATE
    episode.step_once()
    advance(episode, clock, 0.1)
    assert episode.phase is Phase.PLAN
    assert [e.kind for e in episode.events].count("goals_instantiated") == 1
    episode.command("auto")
    advance(episode, clock, 40)
    assert episode.outcome == "success"


def test_the_operators_time_before_a_step_is_not_the_persons_stillness_nor_the_time_limit(make_episode):
    """A person still for longer than the stillness timeout and the time limit while the operator
    reads the console: the episode waits for Step, it does not end not_still or time_limit."""
    episode, clock, robot = make_episode(still_timeout_s=12.0, max_duration_s=20.0)
    episode.command("step")
    advance(episode, clock, 30)
    assert not episode.done, [e.kind for e in episode.events]
    assert "stillness_wait" not in [e.kind for e in episode.events]
    assert episode.phase is Phase.WAIT_STILL
    episode.step_once()
    advance(episode, clock, 0.1)
    assert episode.phase is Phase.INSTANTIATE


def test_steps_pressed_while_a_phase_waits_release_one_phase_not_a_burst(make_episode):
    episode, clock, robot = make_episode()
    episode.command("step")
    for _ in range(3):  # pressed before the first frame: the first phase waits for a still person
        episode.step_once()
    advance(episode, clock, 12)
    assert episode.phase is Phase.INSTANTIATE, "one press pending: one phase ran once the person was still"
    episode.step_once()
    advance(episode, clock, 0.1)
    assert episode.phase is Phase.PLAN


def test_pause_halts_the_arm_and_abort_ends_the_episode(make_episode):
    episode, clock, robot = make_episode()
    for _ in range(30 * 30):
        clock.advance(1 / 30)
        episode.tick(clock.now())
        if robot.is_moving(clock.now()):
            break
    assert robot.is_moving(clock.now())
    episode.command("paused")
    advance(episode, clock, 3)
    assert not robot.is_moving(clock.now())
    assert any(e.kind == "execution_halted" and e.why == "operator_pause" for e in episode.events)
    assert not episode.done
    episode.command("aborted")
    assert episode.done and episode.outcome == "aborted"
    with pytest.raises(UnknownNameError, match="auto"):
        episode.command("faster")
