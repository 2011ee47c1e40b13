"""The engine asks for a lower head when no placement serves the hat for this body, and no sooner.

On the engine's fakes (tests/engine/conftest.py): a person who lowers the head
(bends the knees) when Baxter's screen asks, down to a floor of their own, and
feasible sets that serve only the body the engine sizes from a lower head.
"""

from __future__ import annotations

import numpy as np
import pytest

from app.body.person import PersonModel
from app.engine import events as ev
from app.feasible.placements import BodySize, FeasibleSet, FeasibleSetParams, part_values_at
from app.learning.constraints import Constraint, ConstraintModel

TALL = 1.98  # [m] a person whose head is too high for the hat at every placement (in these fakes)
FLOOR_DZ = -0.25  # [m] as far down as the kneeling person goes (a hidden limit)


def sets_serving(min_height: float, max_height: float):
    """P with one placement for body sizes in [min_height, max_height], empty for the others."""
    pts = np.array([[0.65, 0.0, 0.0]])
    values = part_values_at(PersonModel(1.7, False), pts)

    def sets(template: str, body: BodySize) -> FeasibleSet:
        ok = np.array([min_height <= body.height_m <= max_height])
        return FeasibleSet(template, body, FeasibleSetParams(), pts, ok, ok, values)

    return sets


def test_too_tall_for_every_placement_is_asked_to_lower_the_head_then_served(engine_run, fake_person):
    person = fake_person(TALL, floor_dz=FLOOR_DZ)
    r = engine_run(person=person, sets=sets_serving(1.6, 1.9))  # 1.98 m: no placement; 10 cm lower: one
    r.until_done()
    shown = r.events(ev.RequestShown)
    assert [(e.action, e.part, e.text) for e in shown] == [("down", "head", "Please lower your head 10 cm")]
    assert r.episode.outcome == "success" and r.finished.requests == 1
    assert person.dz == pytest.approx(-0.10)
    assert not r.events(ev.PlacementChosen)  # the person stays where they are: no walk asked


def test_a_person_who_fits_is_never_asked_to_lower_the_head(engine_run, fake_person):
    person = fake_person(1.7, floor_dz=FLOOR_DZ)
    r = engine_run(person=person, sets=sets_serving(1.6, 1.9))
    r.until_done()
    assert r.episode.outcome == "success" and not r.events(ev.RequestShown)


def test_a_known_head_floor_keeps_the_engine_from_asking_and_it_says_no_placement(engine_run, fake_person):
    person = fake_person(TALL, floor_dz=FLOOR_DZ)
    head_z = person.frame(0.0).joints[0, 2]
    floor = Constraint("head", "z", ">", float(head_z) - 0.03, ns=1)  # learned: it went only 3 cm lower
    r = engine_run(person=person, sets=sets_serving(1.6, 1.9), constraints=ConstraintModel((floor,)))
    r.until_done()
    assert r.episode.outcome == "no_placement" and not r.events(ev.RequestShown)
    assert "therapist" in r.events(ev.NoPlacement)[0].advice
