"""The episode list: filters, newest first, interrupted episodes, the source column and its migration."""

from __future__ import annotations

import json
from datetime import UTC, datetime, timedelta

import pytest
from alembic import command
from alembic.config import Config
from sqlalchemy import text
from sqlmodel import Session

from app.cli import main
from app.errors import InvalidInputError
from app.storage import append_events, create_engine_for, create_user, finish_episode, init_db, memory_engine
from app.storage.db import ALEMBIC_INI, MIGRATIONS_DIR, foreign_keys_off
from app.storage.episode_list import list_summaries
from app.storage.episodes import start_episode
from app.storage.models import EpisodeRow


def _dead_pid() -> int:
    import subprocess

    p = subprocess.Popen(["true"])
    p.wait()
    return p.pid


def _episode(s, user, task="hat", outcome="success", source="simulated", days_ago=0, requests=1, killed=True):
    ep = start_episode(s, user, task, "paper", source=source)
    ep.started = datetime.now(UTC) - timedelta(days=days_ago)
    if outcome is None and killed:  # its writer is gone (this test process would still be recording it)
        ep.info = {**ep.info, "recorder": {**ep.info["recorder"], "pid": _dead_pid()}}
    s.add(ep)
    s.commit()
    append_events(
        s,
        ep.id,
        [
            (0, 0.0, "episode_started", {}),
            (1, 2.0, "request_shown", {"text": "Please move"}),
            (2, 4.5, "user_moving", {}),
        ],
    )
    if outcome is not None:
        finish_episode(s, ep.id, outcome, requests, 9.0)
    return ep.id


@pytest.fixture
def engine():
    engine = memory_engine()
    with Session(engine) as s:
        ann, bob = create_user(s, "ann"), create_user(s, "bob")
        _episode(s, ann, days_ago=3)
        _episode(s, bob, task="jacket", outcome="no_placement", source="live", days_ago=2)
        _episode(s, ann, outcome=None, source="recording", days_ago=1)  # killed mid-episode
        _episode(s, ann, outcome="interrupted", days_ago=0)  # marked so at the next start
    return engine


def test_newest_first_with_user_task_date_outcome_requests_duration_and_source(engine):
    with Session(engine) as s:
        rows = list_summaries(s)
    assert [r.id for r in rows] == [4, 3, 2, 1]
    bob = rows[2]
    assert (bob.user, bob.task, bob.outcome, bob.n_requests, bob.duration_s, bob.source) == (
        "bob",
        "jacket",
        "no_placement",
        1,
        9.0,
        "live",
    )


def test_an_episode_without_outcome_lists_as_interrupted_with_its_stored_time_and_requests(engine):
    with Session(engine) as s:
        cut = list_summaries(s, outcome="interrupted")
    assert [r.id for r in cut] == [4, 3]
    assert cut[1].interrupted and cut[1].duration_s == 4.5 and cut[1].n_requests == 1
    assert cut[1].source == "recording"


def test_filters_by_user_task_outcome_and_day(engine):
    with Session(engine) as s:
        assert [r.id for r in list_summaries(s, user="ann")] == [4, 3, 1]
        assert [r.id for r in list_summaries(s, task="jacket")] == [2]
        assert [r.id for r in list_summaries(s, outcome="success")] == [1]
        day = (datetime.now(UTC) - timedelta(days=2)).date()
        assert [r.id for r in list_summaries(s, since=day.isoformat(), until=day.isoformat())] == [2]
        assert [r.id for r in list_summaries(s, since=day)] == [4, 3, 2]


def test_bad_filters_say_what_is_valid(engine):
    with Session(engine) as s:
        with pytest.raises(InvalidInputError, match="valid: .*no_placement.*success"):
            list_summaries(s, outcome="won")
        with pytest.raises(InvalidInputError, match="YYYY-MM-DD"):
            list_summaries(s, since="last week")
        with pytest.raises(InvalidInputError, match="unknown user 'zed'"):
            list_summaries(s, user="zed")
        with pytest.raises(InvalidInputError, match="valid: simulated, live, recording"):
            start_episode(s, "ann", "hat", "paper", source="webcam")


def test_cli_list_json_and_table(tmp_path, capsys):
    db = f"sqlite:///{tmp_path / 'd.sqlite'}"
    e = create_engine_for(db)
    init_db(e)
    with Session(e) as s:
        _episode(s, create_user(s, "ann"), outcome=None)
    assert main(["episodes", "list", "--db", db, "--json"]) == 0
    (row,) = json.loads(capsys.readouterr().out)
    assert row["outcome"] == "interrupted" and row["user"] == "ann" and row["source"] == "simulated"
    assert main(["episodes", "list", "--db", db, "--outcome", "interrupted"]) == 0
    out = capsys.readouterr().out
    assert "interrupted" in out and "ann" in out
    assert main(["episodes", "show", "1", "--db", db]) == 0
    assert "Please move" in capsys.readouterr().out
    assert main(["episodes", "list", "--db", db, "--since", "2026-13-01"]) == 2


def test_migration_0004_gives_stored_episodes_the_simulated_source(tmp_path):
    url = f"sqlite:///{tmp_path / 'old.sqlite'}"
    engine = create_engine_for(url)
    cfg = Config(str(ALEMBIC_INI))
    cfg.set_main_option("script_location", str(MIGRATIONS_DIR))
    with engine.connect() as conn, foreign_keys_off(conn), conn.begin():
        cfg.attributes["connection"] = conn
        command.upgrade(cfg, "0001")
        conn.execute(
            text("INSERT INTO users (name, seated, notes, created) VALUES ('ann', 0, '', '2026-01-01')")
        )
        conn.execute(
            text(
                "INSERT INTO episodes (user_id, task, policy, seed, simulated, started, n_requests, info)"
                " VALUES (1, 'hat', 'paper', 0, 1, '2026-01-02', 0, '{}')"
            )
        )
    init_db(engine)
    with Session(engine) as s:
        assert s.get(EpisodeRow, 1).source == "simulated"
        with pytest.raises(Exception, match="ck_episodes_source|CHECK"):
            s.execute(text("UPDATE episodes SET source = 'webcam'"))
            s.commit()


def test_an_episode_whose_writer_still_runs_lists_as_recording_not_interrupted(engine):
    with Session(engine) as s:
        ann = create_user(s, "cy")
        live = _episode(s, ann, outcome=None, killed=False)  # this process is its recorder, alive
        rows = {r.id: r for r in list_summaries(s)}
    assert rows[live].outcome == "recording" and not rows[live].interrupted
    assert rows[3].outcome == "interrupted"
