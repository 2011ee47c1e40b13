"""What counts as the user's answer to a request (issue 17): a move of the asked part, once they could react.

A tracker glitch on another part, or the tail of the previous move seen just
after a request is shown, used to be taken as the answer: the expectation was
judged before the person moved, failed, and the paper's inference learned a
limit where there is none (6 of 240 `--as-paper` trials ended `no_placement`).
"""

from __future__ import annotations

from dataclasses import replace

import pytest

from app.body.person import Placement
from app.clock import SimulatedClock
from app.engine.episode import EpisodeSettings
from app.experiments.protocols import FAR_START
from app.learning.constraints import ConstraintModel
from app.session.world import episode_for
from app.simuser.profile import load_profile
from app.simuser.user import SimulatedUser

pytestmark = pytest.mark.slow

ARM = ("right_elbow", "right_hand")
REACTION_S = 3.0  # [s] the person starts every move this long after the request


class Glitch:
    """The simulated person, with every joint of ``joints`` shifted 6 cm for ``length_s`` at ``after_s``
    after each request is shown: a tracker glitch (or the tail of a move) before the person reacts."""

    def __init__(self, user: SimulatedUser, joints: tuple[str, ...] | None, after_s: float, length_s: float):
        self.user, self.joints, self.after_s, self.length_s = user, joints, after_s, length_s
        self.windows: list[tuple[float, float]] = []

    def show(self, request, text):
        if request is not None:
            t = self.user.clock.now() + self.after_s
            self.windows.append((t, t + self.length_s))
        self.user.show(request, text)

    def robot_state(self, moving, grippers):
        self.user.robot_state(moving, grippers)

    def frames_until(self, t):
        frames = self.user.frames_until(t)
        for f in frames:
            if any(a <= f["t"] < b for a, b in self.windows):
                for name, xyz in f["joints"].items():
                    if self.joints is None or name in self.joints:
                        f["joints"][name] = [xyz[0] + 0.06, xyz[1], xyz[2]]
        return frames

    def occupancy_grid(self, frame):
        return self.user.occupancy_grid(frame)


@pytest.fixture(scope="module")
def first_check(sim_world):
    def first_check(joints, after_s: float, length_s: float):
        """(the first expectation_checked event, the person's first response) of an out-of-reach start."""
        world = sim_world
        profile = replace(
            load_profile("tall"), fidget_rate_per_min=0.0, reaction_mean_s=REACTION_S, reaction_sd_s=0.0
        )
        clock = SimulatedClock()
        start = Placement(FAR_START.x, FAR_START.y, FAR_START.yaw)
        user = SimulatedUser(profile, world.camera, seed=4, clock=clock, start=start)
        side = Glitch(user, joints, after_s, length_s)
        episode, _ = episode_for(
            world, side, "hat", ConstraintModel(), EpisodeSettings(policy="paper", seed=4)
        )
        for k in range(1, 60 * 30):
            clock.advance_to(k / 30)
            episode.tick(clock.now())
            checks = [e for e in episode.events if e.kind == "expectation_checked"]
            if checks or episode.done:
                break
        assert checks, [e.kind for e in episode.events]
        return checks[0], user.responses[0]

    return first_check


def test_a_glitch_of_another_part_is_not_the_answer_to_a_request(first_check):
    # asked to come forwards (the torso), the tracker jumps the right arm 1 s later
    check, response = first_check(ARM, after_s=1.0, length_s=0.2)
    assert check.t >= response.t_start + response.duration - 0.1  # judged once the person moved
    assert check.met, check.to_payload()


def test_a_move_seen_before_the_person_could_react_is_not_the_answer(first_check):
    # the whole skeleton jumps just after the request is shown (as the tail of a move looks)
    check, response = first_check(None, after_s=0.05, length_s=0.15)
    assert check.t >= response.t_start + response.duration - 0.1
    assert check.met, check.to_payload()
