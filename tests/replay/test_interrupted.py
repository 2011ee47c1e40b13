"""A run killed mid-episode leaves an episode that lists as interrupted and replays to its last frame."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time

import pytest
from sqlalchemy import text
from sqlmodel import Session

from app.replay.loader import EpisodeReplay
from app.storage import create_engine_for
from app.storage.episode_list import list_summaries

pytestmark = pytest.mark.slow


def test_a_killed_run_lists_as_interrupted_and_replays(tmp_path):
    url = f"sqlite:///{tmp_path / 'killed.sqlite'}"
    code = f"from app.bench.replay import make_long_episode; make_long_episode({url!r}, 10.0, event_batch=1)"
    env = os.environ | {"PYTHONPATH": os.getcwd()}
    proc = subprocess.Popen([sys.executable, "-c", code], env=env, start_new_session=True)
    try:
        deadline = time.monotonic() + 300
        while time.monotonic() < deadline and proc.poll() is None:
            time.sleep(0.5)
            if (tmp_path / "killed.sqlite").exists() and _frames(url) >= 600:
                break
        assert proc.poll() is None, "the run ended before it could be killed"
        os.killpg(proc.pid, signal.SIGKILL)
        proc.wait()
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait()
    engine = create_engine_for(url)
    with Session(engine) as s:
        (row,) = list_summaries(s)
        assert row.interrupted and row.outcome == "interrupted" and row.duration_s > 0
        (same,) = list_summaries(s, outcome="interrupted")
        replay = EpisodeReplay(s, row.id)
    assert replay.n_frames >= 600  # what was committed before the kill
    last = replay.frame(replay.n_frames - 1)
    end = replay.at(replay.duration)
    assert end.started and end.outcome == "interrupted"  # no end was stored: it stops at the last item
    assert replay.at(replay.duration - 1.0).outcome is None  # and says so only there
    assert end.skeleton_t == pytest.approx(last.t - replay.clock_t0, abs=1e-6)
    # The list reads the frames' span (no event payload in SQL), the replay the clock's start: a frame apart.
    assert replay.duration == pytest.approx(row.duration_s, abs=0.07)


def _frames(url: str) -> int:
    try:
        with create_engine_for(url).connect() as c:  # (live chunks are committed every 2 s)
            return int(c.execute(text("SELECT coalesce(sum(n_frames), 0) FROM frame_chunks")).scalar() or 0)
    except Exception:
        return 0
