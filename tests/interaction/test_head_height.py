"""No placement serves a goal on the head: the engine asks for a lower head (app/interaction/head_height.py).

The feasible sets here are small hand-made ones (which body sizes have a
placement at all): what is tested is the choice of the request, not P.
"""

from __future__ import annotations

import numpy as np
import pytest

from app.body.person import HEAD_CENTRE
from app.clock import SimulatedClock
from app.errors import InvalidInputError
from app.feasible.placements import BodySize, FeasibleSet, FeasibleSetParams, estimate_body_size
from app.interaction.head_height import body_size_of, head_target
from app.interaction.planner import plan_interactions
from app.learning.constraints import Constraint
from app.simuser.profile import load_profile
from app.simuser.user import SimulatedUser
from app.tasks.loader import load_template
from app.vision.camera import load_camera


class fake_sets:  # noqa: N801 - used as the function it stands for
    """P with one feasible placement for the sizes in ``serving``, none for every other size;
    ``asked``: the sizes asked for, in order."""

    def __init__(self, serving: set[BodySize]) -> None:
        self.serving = serving
        self.asked: list[BodySize] = []

    def __call__(self, template: str, body: BodySize) -> FeasibleSet:
        self.asked.append(body)
        ok = body in self.serving
        return FeasibleSet(
            template,
            body,
            FeasibleSetParams(),
            np.array([[0.7, 0.0, 0.0]]),
            np.array([ok]),
            np.array([ok]),
            np.zeros((1, 4, 4)),
        )


def tall():
    """The tall person's tracked frames (world, 1 s) and body state."""
    clock = SimulatedClock()
    user = SimulatedUser(load_profile("tall"), load_camera(), seed=0, clock=clock)
    clock.advance(1.0)
    frames = user.world_frames_until(clock.now())
    return frames, user.ground_truth().body_state()


HAT = load_template("hat")


def test_the_size_with_a_lower_head_is_what_the_engine_would_estimate_then():
    frames, body = tall()
    size = body_size_of(frames)
    assert size == BodySize.binned(float(np.median([estimate_body_size(f).height_m for f in frames])), False)
    lower = body_size_of(frames, -0.10)
    assert lower.height_m == pytest.approx(size.height_m - 0.10 / HEAD_CENTRE, abs=0.05)
    assert lower.height_m < size.height_m and not lower.seated
    with pytest.raises(InvalidInputError, match="at least one tracked frame"):
        body_size_of([])


def test_no_placement_for_this_head_but_for_one_10_cm_lower_asks_down_on_the_head():
    frames, body = tall()
    sets = fake_sets({body_size_of(frames, -0.10)})
    z = head_target(HAT, sets, frames, body)
    assert z == pytest.approx(body.value("head", "z") - 0.10)
    here = (body["torso"].position[0], body["torso"].position[1], body.user_yaw)
    (r,) = plan_interactions(body, here, z_targets={"head": z})
    assert (r.action, r.part, r.text) == ("down", "head", "Please lower your head 10 cm")


def test_no_lowering_when_a_placement_serves_the_body_or_the_goals_are_not_on_the_head():
    frames, body = tall()
    assert head_target(HAT, fake_sets({body_size_of(frames)}), frames, body) is None  # a placement does it
    sleeve = load_template("jacket_sleeve")
    sets = fake_sets({body_size_of(frames, -0.05)})
    assert head_target(sleeve, sets, frames, body) is None  # goals on the arm: a lower head does not help
    assert sets.asked == []
    assert head_target(HAT, fake_sets(set()), frames, body) is None  # nothing within 15 cm helps either


def test_a_learned_head_floor_is_not_asked_past_and_a_bad_step_is_refused():
    frames, body = tall()
    z = body.value("head", "z")
    sets = fake_sets({body_size_of(frames, -0.10)})
    floor = Constraint("head", "z", ">", z - 0.07, ns=2)  # stopped 7 cm lower before
    assert head_target(HAT, sets, frames, body, [floor]) is None
    lower = Constraint("head", "z", ">", z - 0.12)
    assert head_target(HAT, sets, frames, body, [lower]) == pytest.approx(z - 0.10)
    with pytest.raises(InvalidInputError, match="positive distance"):
        head_target(HAT, sets, frames, body, steps_m=(0.0,))
