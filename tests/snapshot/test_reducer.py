"""The snapshot reducer: a stored episode reduces to the snapshots its live run showed, tick by tick."""

from __future__ import annotations

import numpy as np
import pytest
from sqlmodel import Session

from app.clock import SimulatedClock
from app.engine import events as ev
from app.engine.payloads import grid_from_payload, grid_payload, trajectory_from_payload, trajectory_payload
from app.errors import InvalidInputError, WrongTypeError
from app.screen import ScreenState
from app.session.commands import StartEpisode
from app.session.recorder import Recorder
from app.session.runner import SessionRunner
from app.snapshot import Snapshot, Tick, record_items, reduce, snapshots_at, stored_events
from app.storage import episodes as ep_store
from app.storage.db import create_engine_for


@pytest.fixture(scope="module")
def _runner(sim_world):
    def _runner(recorder=None) -> SessionRunner:
        world = sim_world
        return SessionRunner(
            world.planner, clock=SimulatedClock(), recorder=recorder, feasible_params=sim_world.params
        )

    return _runner


def _same(a: Snapshot, b: Snapshot, t: float) -> None:
    where = f"at t = {t:.3f} s"
    for name in ("phase", "line", "mode", "outcome", "requests", "tracking", "goal_index", "placement"):
        assert getattr(a, name) == getattr(b, name), f"{name} differs {where}"
    assert a.screen == b.screen, f"Baxter's screen differs {where}"
    for arm in ("left", "right"):
        np.testing.assert_allclose(a.q[arm], b.q[arm], atol=1e-9, err_msg=f"{arm} arm {where}")
    assert (a.skeleton is None) == (b.skeleton is None), where
    if a.skeleton is not None:  # stored frames keep millimetres
        np.testing.assert_allclose(a.skeleton, b.skeleton, atol=6e-4, err_msg=f"skeleton {where}")
    assert [c.to_dict() for c in a.constraints] == [c.to_dict() for c in b.constraints], where
    assert a.active == b.active, where
    assert [(g.name, g.arm) for g in a.goals] == [(g.name, g.arm) for g in b.goals], where
    assert (a.grid is None) == (b.grid is None), where
    if a.grid is not None:
        np.testing.assert_allclose(a.grid.points, b.grid.points, atol=1e-9)
    assert (a.path is None) == (b.path is None), f"planned path {where}"
    assert (a.feasible is None) == (b.feasible is None), f"P {where}"
    if a.feasible is not None:
        np.testing.assert_array_equal(a.feasible, b.feasible, err_msg=f"P {where}")


@pytest.mark.slow
def test_a_stored_episode_reduces_to_the_live_snapshots_tick_by_tick(tmp_path, _runner):
    url = f"sqlite:///{tmp_path / 'snap.sqlite'}"
    runner = _runner(Recorder(url))
    live: dict[float, Snapshot] = {}
    runner.on_snapshot = lambda s: live.__setitem__(s.t, s)  # the last snapshot of each tick
    runner.put(StartEpisode(profile="short_wheelchair", policy="fewest-requests"))
    runner.run_until_done(300)
    final = runner.state.snapshot
    assert final.outcome is not None and final.requests >= 1
    with Session(create_engine_for(url)) as session:
        record = ep_store.load_episode(session, runner.state.episode_id)
    items = record_items(stored_events(record.events), record.frames)
    times = sorted(live)
    replayed = list(snapshots_at(items, times))
    moved = 0
    for t, r in zip(times, replayed, strict=True):
        _same(live[t], r, t)
        moved += bool(live[t].robot_moving)
    assert moved > 30, "the robot moved during the episode: its joints were compared in motion"
    assert any(s.path is not None for s in live.values()) and any(s.grid is not None for s in live.values())
    assert replayed[-1].screen.text == final.screen.text
    p = final.feasible  # P from the record: the console's points, drawn without the runner
    assert p is not None and p.shape[1] == 3 and len(p) > 10
    assert np.min(np.linalg.norm(p[:, :2] - final.placement[:2], axis=1)) < 1e-3, "the choice is in P"


def test_the_reducer_follows_a_request_and_a_learned_constraint():
    s = reduce(Snapshot(), ev.EpisodeStarted(0.0, "A1.1", user="u", q0={"left": [0] * 7, "right": [0] * 7}))
    s = reduce(s, ev.PhaseChanged(0.5, "A1.8", phase="request"))
    s = reduce(s, ev.ScreenShown(0.5, "A1.8", text="Please come closer", action="forwards", amount=0.3,
                                 part="torso", index=1, of=2))  # fmt: skip
    after = {"part": "head", "axis": "x", "op": ">", "bound": 0.9, "ns": 1, "uid": "c1"}
    s = reduce(
        s, ev.ConstraintChanged(3.0, "A1.8", change="inferred", constraint="head.x > 0.900", after=after)
    )
    s = reduce(s, Tick(3.1))
    assert s.line == "A1.8" and s.phase == "request" and s.t == 3.1
    assert s.screen == ScreenState("Please come closer", "forwards", "torso", 0.3, 1, 2)
    assert s.screen.step_words == "Step 1 of 2"
    assert [c.text for c in s.constraints] == ["head.x > 0.900"] and s.is_active(s.constraints[0]) is None
    s = reduce(s, ev.PlacementChosen(4.0, "A1.6", placement=[1.0, 0.0, 0.0], active_uids=["c1"]))
    assert s.is_active(s.constraints[0]) is True and s.placement == (1.0, 0.0, 0.0)
    assert s.feasible is None
    P = [[1.0, 0.0, 0.0], [1.1, 0.1, 0.2]]
    s = reduce(s, ev.PlacementChosen(4.0, "A1.6", placement=[1.0, 0.0, 0.0], feasible=P))
    s = reduce(s, ev.PlacementChosen(9.0, "A1.6", placement=[1.1, 0.1, 0.2]))  # the same P: not repeated
    np.testing.assert_array_equal(s.feasible, P)
    with pytest.raises(WrongTypeError, match="engine events, SkeletonFrames or Ticks"):
        reduce(s, "head.x > 0.9")


def test_payloads_round_trip_and_damage_is_reported(person_grid):
    from app.planning.trajectory import time_parameterize

    grid = person_grid(1.3, 0.9)
    back = grid_from_payload(grid_payload(grid))
    assert back is not None and len(back) == len(grid)
    np.testing.assert_allclose(np.sort(back.points, axis=0), np.sort(grid.points, axis=0), atol=1e-9)
    path = np.array([np.zeros(7), np.full(7, 0.3), np.full(7, -0.2)])
    traj = time_parameterize(path, np.ones(7), np.ones(7) * 2, 0.5)
    again = trajectory_from_payload(trajectory_payload(traj))
    for t in np.linspace(0, traj.duration, 17):
        np.testing.assert_array_equal(again.sample(t)[0], traj.sample(t)[0])
    np.testing.assert_array_equal(again.halt(0.7).end_q, traj.halt(0.7).end_q)
    with pytest.raises(InvalidInputError, match="trajectory is incomplete"):
        trajectory_from_payload({"waypoints": [[0] * 7]})
    with pytest.raises(InvalidInputError, match="grid is incomplete or damaged"):
        grid_from_payload({**grid_payload(grid), "bits": "AAAA"})


@pytest.mark.parametrize(
    ("event", "tracking"),
    [
        (ev.UserStopped(1.0, "A2.8"), "stopped"),
        (ev.UserMoving(1.0, "A2.8"), "moving"),
        (ev.TrackerLost(1.0, "A2.8"), "lost"),
        (ev.TrackerBack(1.0, "A2.8"), "tracked"),
    ],
)
def test_each_tracking_event_sets_the_tracking_state_the_operator_sees(event, tracking):
    after = reduce(Snapshot(), event)
    assert (after.tracking, after.line) == (tracking, "A2.8")
