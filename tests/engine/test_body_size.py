"""The engine keeps one body size (one P) while the tracker's estimate wanders near a bin's edge.

A 1.62 m person lies 0.5 cm from the edge of the 1.60 m and 1.65 m bins of P; the tracker's
noise, correlated over a second, moved the estimate 1.5 cm from one stop to the next, and the
engine then mixed the two sets (a placement of one, the arm height of the other).
"""

from __future__ import annotations

import numpy as np
import pytest

from app.body.person import PersonModel, Placement
from app.engine import events as ev
from app.engine.body_size import kept_size
from app.errors import InvalidInputError
from app.feasible.placements import (
    BodySize,
    FeasibleSet,
    FeasibleSetParams,
    estimate_body_size,
    part_values_at,
)
from app.interaction.head_height import body_size_of, measured_height
from app.requests import ACTION_SIGN
from app.skeleton import JOINT_INDEX, SkeletonFrame
from tests.engine.conftest import Person

HEAD = JOINT_INDEX["head"]


def frames(height_m: float, head_dz: float = 0.0, seated: bool = False, n: int = 10) -> list[SkeletonFrame]:
    j = PersonModel(height_m, seated).skeleton(Placement(0.9, 0.0, 0.0))
    j[HEAD, 2] += head_dz
    return [SkeletonFrame(0.1 * k, j.copy(), "world") for k in range(n)]


def test_a_wander_across_a_bins_edge_keeps_the_size_a_real_change_does_not():
    first = kept_size(None, frames(1.62))
    assert first.size == BodySize(1.6, False)
    wandered = kept_size(first, frames(1.62, head_dz=+0.013))  # measured 1.634 m: bin 1.65 alone
    assert wandered.size == first.size and wandered.height_m == pytest.approx(1.627, abs=1e-3)
    assert BodySize.binned(measured_height(frames(1.62, head_dz=+0.013))[0], False) == BodySize(1.65, False)
    for kept in (first, wandered):  # a head lowered 5 cm on request (5.3 cm of height): a new size
        assert kept_size(kept, frames(1.62, head_dz=-0.05)).size == BodySize(1.55, False)
    assert kept_size(first, frames(1.62, seated=True)).size.seated  # sat down: a new size at once


def test_the_kept_size_and_a_head_lowering_bin_the_same_median_height():
    """Two frames either side of the 1.625 m edge: the median of their bins (1.60, 1.65) fell
    between the bins and rounded to 1.60, the bin of their median height (1.627 m) is 1.65; the
    kept size said one, the head lowering's rule the other. One rule now: the bin of the median."""
    two = [frames(1.62, n=1)[0], frames(1.62, head_dz=+0.013, n=1)[0]]
    bins = [estimate_body_size(f) for f in two]
    assert bins == [BodySize(1.6, False), BodySize(1.65, False)]  # the edge lies between them
    assert BodySize.binned(float(np.median([b.height_m for b in bins])), False) == BodySize(1.6, False)
    assert kept_size(None, two).size == body_size_of(two) == BodySize(1.65, False)
    assert body_size_of(two, -0.05) == BodySize.binned(measured_height(two, -0.05)[0], False)


def test_kept_size_needs_frames_and_a_positive_change():
    with pytest.raises(InvalidInputError, match="at least one tracked frame"):
        kept_size(None, [])
    with pytest.raises(InvalidInputError, match="change of height"):
        kept_size(None, frames(1.7), change_m=0.0)


def stepping_person(base: type[Person], wander_m: float = 0.013) -> Person:
    """1.62 m, steps as asked, tracked ``wander_m`` taller after 1.5 s (the tracker's slow noise
    on the head)."""

    class Wandering(base):
        def show(self, request, text: str) -> None:
            super().show(request, text)
            if request is not None and request.action in ("forwards", "backwards"):
                p = self.placement
                self.placement = Placement(p.x + ACTION_SIGN[request.action] * request.amount, p.y, p.yaw)

        def frame(self, t: float) -> SkeletonFrame:
            f = super().frame(t)
            if t > 1.5:
                j = f.joints.copy()
                j[HEAD, 2] += wander_m
                return SkeletonFrame(t, j, "world")
            return f

    return Wandering(1.62)


def test_the_engine_asks_one_feasible_set_for_the_whole_episode_of_a_person_near_a_bins_edge(
    engine_run, fake_person
):
    asked: list[BodySize] = []
    pts = np.array([[0.65, 0.0, 0.0], [0.95, 0.0, 0.0], [1.25, 0.0, 0.0]])
    every = np.ones(3, dtype=bool)
    values = part_values_at(PersonModel(1.62, False), pts)

    def sets(template: str, body: BodySize) -> FeasibleSet:
        asked.append(body)
        return FeasibleSet(template, body, FeasibleSetParams(), pts, every, every, values)

    # the sleeve: no goal on the head, so no lowered sizes are asked
    r = engine_run(
        "jacket_sleeve",
        answers=("unreachable", "unreachable", "ok"),
        sets=sets,
        person=stepping_person(fake_person),
    )
    r.until_done()
    assert len(r.events(ev.PlacementChosen)) >= 2 and r.t > 5.0  # sized before and after the wander
    assert set(asked) == {BodySize(1.6, False)}


def test_each_stop_the_engine_reads_is_one_sample_of_the_kept_size(engine_run, fake_person):
    """The size was measured anew, and added to the mean, by every step of a decision that asked
    for it (the head check, the posture, the choice, the selection): 3-8 samples of one stop."""
    r = engine_run(
        "jacket_sleeve",
        answers=("unreachable", "unreachable", "ok"),
        person=stepping_person(fake_person, wander_m=0.0),
        placements=[(0.65, 0.0, 0.0), (0.95, 0.0, 0.0), (1.25, 0.0, 0.0)],
    )
    r.until_done()
    stops = len(r.events(ev.GoalsInstantiated))  # each a stop read: the goals, the grid, the size
    assert len(r.events(ev.PlacementChosen)) >= 2 and stops >= 3
    kept = r.episode._size
    assert kept is not None and kept.n == stops
