"""Replay of a stored episode: seeking to t gives the snapshot of playing from 0 to t."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from sqlmodel import Session

from app.errors import InvalidInputError
from app.replay.loader import EpisodeReplay
from app.snapshot import record_items, snapshots_at, stored_events
from app.storage import memory_engine
from app.storage.episodes import read_events
from app.storage.frames import read_frames

pytestmark = pytest.mark.slow


@pytest.fixture(scope="module")
def stored(store_trial):
    engine = memory_engine()
    eid = store_trial(engine)
    with Session(engine) as s:
        items = record_items(stored_events(read_events(s, eid)), read_frames(s, eid))
        replay = EpisodeReplay(s, eid, keyframe_s=1.5)
    return replay, items


def _same(a, b) -> bool:
    if isinstance(a, np.ndarray) or isinstance(b, np.ndarray):
        return a is None and b is None or np.array_equal(np.asarray(a), np.asarray(b), equal_nan=True)
    if dataclasses.is_dataclass(a) and dataclasses.is_dataclass(b) and type(a) is type(b):
        return all(_same(getattr(a, f.name), getattr(b, f.name)) for f in dataclasses.fields(a))
    if isinstance(a, dict) and isinstance(b, dict):
        return a.keys() == b.keys() and all(_same(a[k], b[k]) for k in a)
    if isinstance(a, tuple | list) and isinstance(b, tuple | list):
        return len(a) == len(b) and all(_same(x, y) for x, y in zip(a, b, strict=True))
    return a == b


def _diff(a, b) -> list[str]:
    return [f.name for f in dataclasses.fields(a) if not _same(getattr(a, f.name), getattr(b, f.name))]


def test_seeking_anywhere_gives_the_snapshot_of_playing_from_the_start(stored):
    replay, items = stored
    times = sorted({*np.linspace(0, replay.duration, 97), *(m.t for m in replay.markers)})
    times += [m.t + 1e-3 for m in replay.markers]
    for t in sorted(times):
        t = min(t, replay.duration)
        (played,) = snapshots_at(items, [t])
        seeked = replay.at(t)
        assert not _diff(seeked, played), f"t = {t:.3f}: {_diff(seeked, played)}"


def test_seeking_backwards_and_forwards_in_any_order_gives_the_same_snapshots(stored):
    replay, _ = stored
    times = np.random.default_rng(0).uniform(0, replay.duration, 40)
    first = {t: replay.at(t) for t in times}
    for t in reversed(times):
        assert _same(replay.at(t), first[t])


def test_the_timeline_marks_requests_with_their_text_and_the_screen_shows_it(stored):
    replay, _ = stored
    requests = [m for m in replay.markers if m.mark == "request"]
    assert [m.label for m in requests] == ["Please move 45 cm towards me", "Please move 60 cm to your left"]
    for m in requests:
        s = replay.at(m.t)
        assert s.screen.text == m.label and s.line == "A1.8"
    assert replay.next_marker(0.0).kind == "goal_infeasible"  # the first goal out of reach, then the request
    assert replay.previous_marker(requests[1].t) == requests[0]
    end = replay.markers[-1]
    assert end.kind == "episode_finished" and replay.at(replay.duration).outcome == "success"


def test_the_arm_moves_in_replay_as_it_moved(stored):
    replay, _ = stored
    start = next(m for m in replay.markers if m.kind == "execution_started")
    reached = next(m for m in replay.markers if m.kind == "goal_reached")
    mid = replay.at((start.t + reached.t) / 2)
    assert mid.robot_moving
    arm = replay.events[start.index].arm
    assert not np.allclose(replay.at(start.t).q[arm], replay.at(reached.t).q[arm])
    assert np.allclose(replay.at(reached.t).q[arm], replay.events[reached.index].q, atol=1e-6)


def test_frames_and_bad_times(stored):
    replay, items = stored
    assert replay.n_frames == sum(1 for _, x in items if not hasattr(x, "kind"))
    assert replay.frame_at(-5.0) is None
    f = replay.frame_at(replay.duration)
    assert f is not None and f.t == pytest.approx(replay.frame(replay.n_frames - 1).t)
    with pytest.raises(InvalidInputError, match="finite"):
        replay.at(float("nan"))
    assert replay.at(1e9).t == replay.duration  # clamped


def test_the_replay_command_alone_serves_and_stops(tmp_path):
    """``python -m app replay`` (the page on a server of its own, no login) starts, says where, ends."""
    import subprocess
    import sys

    db = f"sqlite:///{tmp_path / 'r.sqlite'}"
    out = subprocess.run(
        [sys.executable, "-m", "app", "replay", "--db", db, "--port", "0", "--headless-seconds", "1"],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert out.returncode == 0, out.stderr
    assert "replay: http://127.0.0.1:" in out.stdout and "Traceback" not in out.stderr
