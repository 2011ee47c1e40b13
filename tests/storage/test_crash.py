"""Crash test of the clinical record: real processes SIGKILLed at random moments, checked after each.

``simulate table1 --db FILE`` and ``python -m app run --db FILE`` (headless) are killed with
SIGKILL at random moments while they record, again and again on one SQLite file. After
each kill: ``PRAGMA integrity_check`` is ok; every episode marked finished is complete (as
many events and frames as its finish recorded, events numbered without a gap, the last one
``episode_finished``); everything seen committed before the kill is still there; and the
episodes the previous kill left unfinished were marked ``interrupted`` by the next start.
SIGTERM ends ``run`` and ``simulate`` as Ctrl-C does.

``DRESSING_CRASH_KILLS=N`` sets the kills per command (default: a few, to keep the suite
short on a shared machine; the README gives a larger run).
"""

from __future__ import annotations

import json
import os
import random
import signal
import sqlite3
import subprocess
import sys
import time
from pathlib import Path

import pytest

from app.session.recorder import Recorder

pytestmark = pytest.mark.slow

ROOT = Path(__file__).resolve().parents[2]
KILLS = int(os.environ.get("DRESSING_CRASH_KILLS", "0"))
STARTUP_TIMEOUT_S = 300.0  # a loaded CI machine: the first start may build a coarse feasible set


@pytest.fixture(autouse=True)
def _feasible_sets_built(sim_world):
    """The coarse feasible sets land in the run's cache dir, which the commands are given."""


def _env() -> dict[str, str]:
    return {**os.environ, "PYTHONUNBUFFERED": "1"}


def _query(db: Path, sql: str, args: tuple = ()) -> list[tuple]:
    c = sqlite3.connect(f"file:{db}?mode=ro", uri=True, timeout=30)
    try:
        return c.execute(sql, args).fetchall()
    finally:
        c.close()


def _committed(db: Path) -> dict[int, tuple[int, int]]:
    """Episode id -> (events, frames) as committed now (what another reader sees)."""
    try:
        rows = _query(
            db,
            "SELECT e.id, (SELECT count(*) FROM events v WHERE v.episode_id = e.id), "
            "(SELECT coalesce(sum(n_frames), 0) FROM frame_chunks f WHERE f.episode_id = e.id) "
            "FROM episodes e",
        )
    except sqlite3.OperationalError:  # no schema yet
        return {}
    return {eid: (n_ev, n_fr) for eid, n_ev, n_fr in rows}


def _recording(db: Path, proc: subprocess.Popen, known: int, want_events: bool) -> None:
    """Wait until the process has started a new episode (and committed events of it)."""
    deadline = time.monotonic() + STARTUP_TIMEOUT_S
    while time.monotonic() < deadline:
        assert proc.poll() is None, f"the command ended early (rc {proc.returncode}): {proc.stdout.read()}"
        new = {e: c for e, c in _committed(db).items() if e > known}
        if new and (not want_events or any(n_ev > 0 for n_ev, _ in new.values())):
            return
        time.sleep(0.2)
    raise AssertionError("the command never started recording")


def _kill_at_random(cmd: list[str], db: Path, rng: random.Random, span_s: float, want_events: bool):
    """Start ``cmd``, wait until it records, SIGKILL it at a random moment; (committed before, ids before)."""
    known = max(_committed(db), default=0)
    proc = subprocess.Popen(
        cmd, cwd=ROOT, env=_env(), stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True
    )
    try:
        _recording(db, proc, known, want_events)
        time.sleep(rng.uniform(0.0, span_s))
        before = _committed(db)
        proc.send_signal(signal.SIGKILL)
        proc.wait(timeout=30)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
        proc.stdout.close()
    return before, known


def _check(db: Path, before: dict[int, tuple[int, int]], started_after: int) -> None:
    assert _query(db, "PRAGMA integrity_check") == [("ok",)]
    now = _committed(db)
    for eid, (n_ev, n_fr) in before.items():  # nothing committed was lost
        assert now[eid][0] >= n_ev and now[eid][1] >= n_fr, (eid, before[eid], now[eid])
    rows = _query(db, "SELECT id, finished, outcome, json_extract(info, '$.recorded') FROM episodes")
    for eid, finished, outcome, recorded in rows:
        seqs = [s for (s,) in _query(db, "SELECT seq FROM events WHERE episode_id = ? ORDER BY seq", (eid,))]
        assert seqs == list(range(len(seqs))), f"episode {eid}: events missing in between"
        if finished is not None:  # finished means complete
            rec = json.loads(recorded)
            assert now[eid] == (rec["events"], rec["frames"]), (eid, outcome, now[eid], rec)
            last = _query(
                db, "SELECT kind FROM events WHERE episode_id = ? ORDER BY seq DESC LIMIT 1", (eid,)
            )
            assert last == [("episode_finished",)], (eid, last)
        elif eid <= started_after:  # left by an earlier kill: the start of this process marked it
            assert outcome == "interrupted", (eid, outcome)


def _final(db: Path) -> None:
    r = Recorder(f"sqlite:///{db}")  # what the next start of either command does
    assert r.warning == ""
    assert _query(db, "SELECT count(*) FROM episodes WHERE finished IS NULL AND outcome IS NULL") == [(0,)]


def _crash_loop(cmd: list[str], db: Path, kills: int, span_s: float, want_events: bool, seed: int) -> int:
    rng = random.Random(seed)
    for _ in range(kills):
        before, started_after = _kill_at_random(cmd, db, rng, span_s, want_events)
        _check(db, before, started_after)
    _final(db)
    return len(_committed(db))


def test_simulate_killed_at_random_moments_leaves_complete_or_interrupted_episodes(tmp_path):
    db = tmp_path / "sim.sqlite"
    cmd = [sys.executable, "-m", "app", "simulate", "table1", "--user", "tall", "--trials", "3"]
    cmd += ["--coarse", "--workers", "1", "--db", f"sqlite:///{db}"]
    kills = KILLS or 2
    assert _crash_loop(cmd, db, kills, 8.0, False, seed=1) >= kills  # each kill hit a run that stored


def test_run_killed_at_random_moments_keeps_its_events_and_is_marked_interrupted(tmp_path):
    db = tmp_path / "run.sqlite"
    cmd = [sys.executable, "-m", "app", "run", "--headless-seconds", "600", "--port", "0", "--coarse"]
    cmd += ["--db", f"sqlite:///{db}"]
    kills = KILLS or 1
    assert _crash_loop(cmd, db, kills, 6.0, True, seed=2) == kills  # one live episode per start
    rows = _query(db, "SELECT outcome FROM episodes")
    assert rows and all(o == "interrupted" for (o,) in rows)


def _until_recording_then(cmd: list[str], db: Path, sig: int) -> tuple[int, str]:
    proc = subprocess.Popen(
        cmd, cwd=ROOT, env=_env(), stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True
    )
    try:
        _recording(db, proc, 0, True)
        proc.send_signal(sig)
        out, _ = proc.communicate(timeout=120)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.communicate()
    return proc.returncode, out


def test_sigterm_ends_run_like_ctrl_c_and_the_episode_is_stored_complete(tmp_path):
    db = tmp_path / "run.sqlite"
    cmd = [sys.executable, "-m", "app", "run", "--headless-seconds", "600", "--port", "0", "--coarse"]
    rc, out = _until_recording_then([*cmd, "--db", f"sqlite:///{db}"], db, signal.SIGTERM)
    assert rc == 0 and "stopping" in out and "Traceback" not in out, out
    _check(db, {}, 0)
    assert _query(db, "SELECT outcome FROM episodes WHERE finished IS NOT NULL") == [("aborted",)]


def test_sigterm_ends_simulate_like_ctrl_c(tmp_path):
    db = tmp_path / "sim.sqlite"
    cmd = [sys.executable, "-m", "app", "simulate", "table1", "--user", "tall", "--trials", "3", "--coarse"]
    rc, out = _until_recording_then([*cmd, "--workers", "2", "--db", f"sqlite:///{db}"], db, signal.SIGTERM)
    assert rc == 130 and "Traceback" not in out, out
    _check(db, {}, 0)
