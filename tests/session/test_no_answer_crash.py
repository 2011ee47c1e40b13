"""A person who never answers, recorded live and killed at random moments (app/engine/no_answer.py).

The engine learns nothing from a request the person never began to answer: the
record must hold no limit for them, whether an episode ended ``no_response``
(its outcome and explanation stored) or was cut off by the kill (marked
interrupted by the next start), and every record must load and replay to its
stored outcome.
"""

from __future__ import annotations

import os
import random
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from sqlalchemy import text
from sqlmodel import Session, select

from app.engine.vocabulary import INTERRUPTED
from app.replay.loader import EpisodeReplay
from app.snapshot import final_snapshot, record_items, stored_events
from app.storage import episodes as ep_store
from app.storage.db import create_engine_for
from app.storage.models import ConstraintRow, EpisodeRow, row_id

ROOT = Path(__file__).resolve().parents[2]
LIVE = [sys.executable, "-m", "tests.support.live_session"]  # URL PROFILE: records until killed


@pytest.mark.slow
def test_a_killed_session_of_a_person_who_never_answers_records_no_limit_and_replays(tmp_path):
    profile = tmp_path / "never_answers.toml"
    tall = ROOT / "models" / "users" / "tall.toml"
    profile.write_text(f'extends = "{tall}"\nname = "never_answers"\ncompliance = 0.0\n', encoding="utf-8")
    url = f"sqlite:///{tmp_path / 'crash.sqlite'}"
    rng = random.Random(12)
    for kind in ("expectation_checked", "episode_finished", "request_shown"):  # kills around each
        proc = subprocess.Popen(
            [*LIVE, url, str(profile)],
            cwd=ROOT,
            stdout=subprocess.PIPE,
            text=True,
            env=os.environ,
        )
        assert proc.stdout is not None and proc.stdout.readline().strip() == "recording"
        _wait_for(url, kind, proc)
        time.sleep(rng.uniform(0.0, 2.0))
        proc.send_signal(signal.SIGKILL)
        proc.wait(30)
    with Session(create_engine_for(url)) as session:
        assert not session.exec(select(ConstraintRow)).all(), "no limit from a person who never moved"
        rows = session.exec(select(EpisodeRow)).all()
        assert any(r.outcome == "no_response" for r in rows), "an episode ended before a kill"
        assert any(r.outcome == INTERRUPTED for r in rows), "a cut-off episode, marked by the next start"
        for row in rows:
            record = ep_store.load_episode(session, row_id(row))
            checks = [e for e in stored_events(record.events) if e.kind == "expectation_checked"]
            assert all(not c.answered and not c.met for c in checks)
            if row.outcome == "no_response":
                (end,) = [e for e in stored_events(record.events) if e.kind == "episode_finished"]
                assert "did not move at all" in end.message and len(checks) == 2
            if not record.events:
                continue
            s = final_snapshot(record_items(stored_events(record.events), record.frames))
            assert s.started and s.user == "never_answers"
            if row.outcome is not None:
                replay = EpisodeReplay(session, row_id(row))
                assert replay.at(replay.duration).outcome == row.outcome


def _wait_for(url: str, kind: str, proc: subprocess.Popen, timeout_s: float = 300.0) -> None:
    """Until the record holds one more event of ``kind`` than when called (commits within 0.5 s)."""
    engine = create_engine_for(url)
    deadline = time.monotonic() + timeout_s
    query = text("SELECT count(*) FROM events WHERE kind = :k")
    try:
        with engine.connect() as c:
            before = c.execute(query, {"k": kind}).scalar() or 0
        while time.monotonic() < deadline:
            assert proc.poll() is None, "the session ended before it could be killed"
            with engine.connect() as c:
                if (c.execute(query, {"k": kind}).scalar() or 0) > before:
                    return
            time.sleep(0.2)
        raise AssertionError(f"no {kind} event was recorded in {timeout_s:.0f} s")
    finally:
        engine.dispose()
