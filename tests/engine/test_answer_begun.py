"""A stop short is judged only once the person has begun to answer (app/engine/response.py).

The stop test sees the tracker's noise too: on the jacket sleeve
(``short_wheelchair_left``, seed 1910160579) a noise excursion read as the torso
"moving" 4 s after "Please move 45 cm towards me", the stop 0.8 s later was
judged before the person had moved, and the paper's rule learned a limit at
where the person sat (``torso.x > 1.443``): no placement was left. Here the
fake vision reports such a "moving, then stopped" while the fake person has not
moved; the request must stay on the screen, nothing may be learned, and a real
stop short must still teach the limit where the person stopped.
"""

from __future__ import annotations

import pytest

from app.body.person import Placement
from app.engine import events as ev

NOISE_PARTS = [("left_arm",), ("torso",), ("head", "torso", "left_arm", "right_arm")]


def _asked_backwards(engine_run):
    """An episode whose first request is "backwards" 30 cm (to x = 0.95 m), just shown."""
    r = engine_run(answers=("unreachable", "ok"), response_timeout_s=15.0)
    r.advance(5.0)
    (shown,) = r.events(ev.RequestShown)
    assert shown.action == "backwards" and shown.part == "torso"
    return r


def _moves(r, parts, seconds=1.0, to_x=None):
    """Vision reports ``parts`` and the user moving for ``seconds``, then stopped; the person goes to
    ``to_x`` meanwhile (None: stays where they are)."""
    r.vision.parts_moving, r.vision.moving = parts, True
    r.advance(seconds / 2)
    if to_x is not None:
        r.person.placement = Placement(to_x, 0.0, 0.0)
    r.advance(seconds / 2)
    r.vision.moving = False
    r.advance(2.0)


@pytest.mark.parametrize("parts", NOISE_PARTS, ids=["arm", "torso", "every part"])
def test_noise_read_as_moving_before_the_person_moved_neither_ends_the_request_nor_teaches(engine_run, parts):
    r = _asked_backwards(engine_run)
    r.person.fidget_m = 0.005  # the tracker's few millimetres, no move
    r.advance(2.0)
    _moves(r, parts)  # the stop test reads the noise as "moving", then "stopped"
    assert not r.events(ev.ExpectationChecked)  # still asked: not judged
    assert not r.events(ev.ConstraintChanged) and not r.episode.constraints.constraints
    assert r.person.screen[-1] == r.events(ev.RequestShown)[0].text
    _moves(r, ("torso", "head"), seconds=2.0, to_x=0.95)  # then the person answers
    (check,) = r.events(ev.ExpectationChecked)
    assert check.met and not r.events(ev.ConstraintChanged)
    r.until_done()
    assert r.episode.outcome == "success" and r.finished.requests == 1


def test_a_real_stop_short_still_teaches_the_limit_where_the_person_stopped(engine_run):
    r = _asked_backwards(engine_run)
    r.advance(2.0)
    _moves(r, ("torso", "head"), seconds=2.0, to_x=0.80)  # 15 cm of the 30 asked, then held there
    (check,) = r.events(ev.ExpectationChecked)
    assert not check.met and check.t < 5.0 + 15.0  # judged at the stop, not after the timeout
    learned = {c.part: c for c in r.episode.constraints.constraints if c.axis == "x"}
    torso = learned["torso"]
    assert torso.op == "<" and torso.bound == pytest.approx(r.episode.body["torso"].position[0], abs=0.01)
    assert torso.bound == pytest.approx(0.80, abs=0.03)  # where the person stopped, not where they sat
