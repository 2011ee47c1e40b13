"""Events turn into (kind, payload) for storage and back for replay, unchanged."""

import json
from typing import Any, cast

import numpy as np
import pytest

from app.engine import events as ev
from app.errors import UnknownNameError


def test_every_event_kind_round_trips_through_json():
    samples = [
        ev.EpisodeStarted(
            0.0, "A1.1", user="ann", task="hat", policy="paper", seed=3, constraints=["head.x > 0.9"]
        ),
        ev.PlanAttempted(1.5, "A2.3", goal="hat", status="ok", timings_ms={"ik": 0.4}, replan=True),
        ev.ExecutionHalted(2.0, "A2.8", goal="hat", why="user_moving", q=np.zeros(7)),
        ev.PlacementChosen(3.0, "A1.6", placement=np.array([0.7, 0.1, 0.0]), policy="paper", candidates=12),
        ev.EpisodeFinished(9.0, "A1.2", outcome="success", requests=2, duration_s=9.0),
    ]
    for e in samples:
        payload = json.loads(json.dumps(e.to_payload()))
        back = ev.event_from_payload(e.kind, payload)
        assert type(back) is type(e)
        assert back.to_payload() == payload


def test_numpy_values_become_plain_lists():
    e = ev.ExecutionHalted(2.0, "A2.8", q=np.arange(7.0))
    assert e.to_payload()["q"] == list(range(7))


def test_unknown_kind_names_the_valid_ones():
    with pytest.raises(UnknownNameError, match="goal_reached"):
        ev.event_from_payload("no_such_event", {})


def test_kinds_are_unique():
    kinds = [cls.kind for cls in ev.EVENT_TYPES.values()]
    assert len(kinds) == len(set(kinds))


def test_an_events_values_cannot_be_changed_by_a_consumer_and_survive_pickling():
    import pickle

    q0 = {"left": [0.0] * 7}
    e = ev.EpisodeStarted(0.0, "A1.1", constraints=["head.x > 0.9"], q0=q0, known=[{"part": "head"}])
    q0["left"][0] = 1.0  # the caller's own list: the event kept a copy
    assert e.q0["left"][0] == 0.0 and e.constraints == ("head.x > 0.9",)
    with pytest.raises(TypeError, match="read-only"):
        cast(Any, e.known[0])["part"] = "torso"  # typed read-only: tried anyway
    with pytest.raises(AttributeError):
        cast(Any, e.q0["left"]).append(1.0)
    stopped = ev.UserStopped(1.0, "A1.3", parts={"head": np.array([0.9, 0.0, 1.6, 0.0])})
    with pytest.raises(ValueError):
        stopped.parts["head"][0] = 0.0
    back = pickle.loads(pickle.dumps(e))
    assert back == e and json.dumps(back.to_payload())
