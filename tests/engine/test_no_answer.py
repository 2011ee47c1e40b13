"""A request the person does not answer at all teaches no limit where they stand (app/engine/no_answer.py).

Traced on ``tall_stiff_arm`` (90 % compliance, seed 1033071480, the hat and the
backpack): the person ignored "Please move 50 cm towards me" and its repeat, the
paper's rule learned ``torso.x > 1.400`` where they stood, at confidence 1, P had
nothing beyond it and the episode ended ``no_placement``. Here the fake person
stands at x = 0.65 m, where the goal is out of reach; P also has x = 0.95 m (and
in one test 0.30 m), where the planner reaches it.
"""

from __future__ import annotations

import pytest

from app.body.person import Placement
from app.engine import events as ev
from app.engine.variants import Variants


class ReachableAway:
    """The planner port: the goal is out of reach within 0.2 m of where the person starts (0.65 m)."""

    def __init__(self, run) -> None:
        self.person, self.inner = run.person, run.planner

    def plan(self, request):
        self.inner.answers = ("unreachable",) if abs(self.person.placement.x - 0.65) < 0.2 else ("ok",)
        return self.inner.plan(request)


def _run(engine_run, placements=((0.65, 0.0, 0.0), (0.95, 0.0, 0.0)), **settings):
    r = engine_run(placements=placements, response_timeout_s=15.0, **settings)
    r.episode.planner = ReachableAway(r)
    return r


def _answer(r, to_x: float) -> None:
    """The person moves to ``to_x`` over 2 s (vision sees it), then stands still."""
    r.vision.parts_moving, r.vision.moving = ("torso", "head"), True
    r.advance(1.0)
    r.person.placement = Placement(to_x, 0.0, 0.0)
    r.advance(1.0)
    r.vision.moving = False
    r.advance(2.0)


def test_a_person_who_ignores_a_request_twice_is_asked_again_and_no_limit_is_learned(engine_run):
    r = _run(engine_run)
    r.advance(5.0 + 15.0 + 15.0 + 1.0)  # the request, its repeat 15 s later, judged 15 s after that
    first, repeat, again = r.events(ev.RequestShown)
    assert first.action == "backwards" and first.text == repeat.text == again.text
    (check,) = r.events(ev.ExpectationChecked)
    assert not check.met and not check.answered
    assert not r.events(ev.ConstraintChanged) and not r.episode.constraints.constraints
    assert r.person.screen[-1] == again.text and not r.episode.done  # asked, not ended
    _answer(r, 0.95)  # this time the person comes
    r.until_done()
    assert r.episode.outcome == "success" and r.finished.requests == 3
    assert not r.episode.constraints.constraints  # nothing in the person's record


def test_the_papers_rule_learns_a_limit_where_the_person_stood_and_says_so_when_no_placement_is_left(
    engine_run,
):
    """``no_answer = "infer"`` (``--as-paper``): the failure of the trace, now explained."""
    r = _run(engine_run, variants=Variants(no_answer="infer"))
    r.until_done()
    (check,) = r.events(ev.ExpectationChecked)
    assert not check.answered
    torso = next(c for c in r.events(ev.ConstraintChanged) if c.constraint.startswith("torso.x <"))
    assert torso.change == "inferred" and "did not move at all for backwards(0.30)" in torso.reason
    assert torso.after["bound"] == pytest.approx(0.65, abs=0.02)  # where the person stood
    assert r.episode.outcome == "no_placement"
    (none,) = r.events(ev.NoPlacement)
    assert "came from no movement at all" in none.advice and "torso.x < 0.6" in none.advice


def test_a_person_held_where_they_stand_is_served_by_a_placement_that_needs_another_move(engine_run):
    r = _run(engine_run, placements=((0.65, 0.0, 0.0), (0.95, 0.0, 0.0), (0.30, 0.0, 0.0)))
    r.advance(5.0 + 15.0 + 15.0 + 1.0)  # cannot step back at all: no move for it nor its repeat
    first, _, other = r.events(ev.RequestShown)
    assert first.action == "backwards" and other.action == "forwards"  # not the unanswered move again
    chosen = r.events(ev.PlacementChosen)[-1]
    assert chosen.placement[0] == pytest.approx(0.30) and chosen.avoided[0].startswith("torso.x < 0.7")
    _answer(r, 0.30)
    r.until_done()
    assert r.episode.outcome == "success" and not r.episode.constraints.constraints


def test_a_short_move_the_stop_test_never_saw_is_an_answer_and_teaches_the_limit_where_it_stopped(engine_run):
    """Held 10 cm on (a limit near the start): a stop short, judged after the repeat as before."""
    r = _run(engine_run)
    r.advance(8.0)
    r.person.placement = Placement(0.75, 0.0, 0.0)  # 10 cm of the 30 asked, too slow for "moving"
    r.advance(30.0)
    (check,) = r.events(ev.ExpectationChecked)
    assert check.answered and not check.met
    torso = next(c for c in r.episode.constraints.constraints if c.part == "torso" and c.axis == "x")
    assert torso.op == "<" and torso.bound == pytest.approx(0.75, abs=0.02)


def test_the_console_says_no_answer_and_an_older_record_without_the_field_reads_as_answered():
    from app.ui.widgets.text import describe_event

    e = ev.ExpectationChecked(35.0, "A1.8", action="backwards", met=False, answered=False)
    assert describe_event(e).endswith("backwards: no answer (asked twice)")
    assert ev.event_from_payload(e.kind, e.to_payload()) == e  # stored and replayed alike
    old = {k: v for k, v in e.to_payload().items() if k != "answered"}  # recorded before the field
    assert ev.event_from_payload(e.kind, old).answered
