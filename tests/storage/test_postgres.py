"""The storage code against a real PostgreSQL server (clinic deployments).

Runs when ``DRESSING_TEST_POSTGRES_URL`` names a database the tests may wipe,
e.g. ``postgresql+psycopg2://postgres@127.0.0.1:55432/dressing_test``;
skipped otherwise.
"""

from __future__ import annotations

import math
import os
import threading

import numpy as np
import pytest
from alembic.autogenerate import compare_metadata
from alembic.migration import MigrationContext
from sqlalchemy import inspect, text
from sqlmodel import Session, SQLModel

from app.learning.constraints import Constraint
from app.skeleton import SkeletonFrame
from app.storage import (
    ConstraintConflictError,
    FrameRecorder,
    add_constraint,
    append_events,
    create_engine_for,
    create_user,
    edit_constraint,
    increment_counters,
    init_db,
    load_constraint_model,
    load_episode,
    start_episode,
)

URL = os.environ.get("DRESSING_TEST_POSTGRES_URL")
pytestmark = pytest.mark.skipif(not URL, reason="set DRESSING_TEST_POSTGRES_URL to test against PostgreSQL")


@pytest.fixture
def engine():
    engine = create_engine_for(URL)
    with engine.begin() as c:  # a clean database for every test
        c.execute(text("DROP SCHEMA public CASCADE"))
        c.execute(text("CREATE SCHEMA public"))
    init_db(engine)
    yield engine
    engine.dispose()


def test_migration_matches_the_models_on_postgres(engine):
    with engine.connect() as c:
        assert (
            compare_metadata(MigrationContext.configure(c, opts={"compare_type": True}), SQLModel.metadata)
            == []
        )
    init_db(engine)  # idempotent


def test_constraints_conflicts_and_concurrent_counters_on_postgres(engine):
    with Session(engine) as s:
        u = create_user(s, "ann", 1.62, True)
        c = add_constraint(s, u, Constraint.parse("head.x > 0.9", source="therapist"), "dr_lee", "wheelchair")
        edit_constraint(s, c.uid, 1, "dr_lee", "tighter", bound=0.95)
        with pytest.raises(ConstraintConflictError):
            edit_constraint(s, c.uid, 1, "dr_kim", "stale", bound=0.8)

    def work():
        for _ in range(25):
            with Session(engine) as s:
                increment_counters(s, c.uid, ns=1, nf=1)

    threads = [threading.Thread(target=work) for _ in range(4)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    with Session(engine) as s:
        got = load_constraint_model(s, "ann").by_uid(c.uid)
    assert (got.ns, got.nf, got.bound, got.version) == (100, 100, 0.95, 2)


def test_episode_events_and_frames_round_trip_on_postgres(engine):
    with Session(engine) as s:
        eid = start_episode(s, create_user(s, "bob"), "hat", "paper", info={"robot": "baxter"}).id
        append_events(s, eid, [(0, 0.0, "a", {"v": math.nan}), (1, 0.5, "b", {"xs": [1, 2]})])
    rec = FrameRecorder(lambda: Session(engine), eid, chunk_frames=10)
    for i in range(25):
        rec.add(SkeletonFrame(i / 30, np.full((15, 3), 0.5 + i / 1000), "world"))
    rec.close()
    with Session(engine) as s:
        r = load_episode(s, eid)
    assert [e.payload for e in r.events] == [{"v": None}, {"xs": [1, 2]}]
    assert len(r.frames) == 25 and abs(r.frames[-1].joints[0, 0] - 0.524) < 1e-3


def test_the_stillness_tolerance_and_its_audit_on_postgres(engine):
    from app.storage.user_settings import set_stillness_tolerance, setting_history, stillness_tolerance

    with Session(engine) as s:
        u = create_user(s, "ann")
        set_stillness_tolerance(s, u, 0.04, who="dr_lee", why="tremor")
        set_stillness_tolerance(s, u, 0.03, who="dr_lee", why="better")
        assert stillness_tolerance(s, "ann") == 0.03
        assert [(e.before, e.after) for e in setting_history(s, u)] == [(None, 0.04), (0.04, 0.03)]


def test_unfinished_episodes_of_dead_writers_are_marked_interrupted_on_postgres(engine):
    import socket
    import subprocess
    import sys

    from app.storage.episodes import finish_episode, list_episodes, mark_interrupted, recorder_id

    dead = subprocess.Popen([sys.executable, "-c", "pass"])
    dead.wait()
    with Session(engine) as s:
        u = create_user(s, "pg-ann", 1.7)
        gone = start_episode(s, u, "hat", "paper")
        gone.info = {"recorder": {"host": socket.gethostname(), "pid": dead.pid}}
        s.add(gone)
        s.commit()
        mine = start_episode(s, u, "hat", "paper")
        assert mine.info["recorder"] == recorder_id()
        done = start_episode(s, u, "hat", "paper")
        finish_episode(s, done.id, "success", 0, 1.0, {"events": 0, "frames": 0})
        assert mark_interrupted(s) == 1
        outcomes = {e.id: e.outcome for e in list_episodes(s)}
    assert outcomes == {gone.id: "interrupted", mine.id: None, done.id: "success"}


def test_episode_list_source_and_json_round_trip_on_postgres(engine):
    from app.storage.episode_io import export_episode, import_episode
    from app.storage.episode_list import list_summaries
    from app.storage.models import EpisodeRow

    with Session(engine) as s:
        u = create_user(s, "ann")
        ep = start_episode(s, u, "hat", "paper", source="live")
        append_events(
            s, ep.id, [(0, 0.0, "episode_started", {}), (1, 3.5, "request_shown", {"text": "Please"})]
        )
        rec = FrameRecorder(lambda: Session(engine), ep.id)
        for i in range(40):
            rec.add(SkeletonFrame(i / 30, np.full((15, 3), 0.5 + i / 1000)))
        rec.flush()
        (row,) = list_summaries(s, outcome="interrupted")
        assert (row.source, row.duration_s, row.n_requests) == ("live", 3.5, 1)
        doc = export_episode(s, ep.id)
        new = import_episode(s, doc)
        again = export_episode(s, new)
        assert s.get(EpisodeRow, new).source == "live"
    doc["episode"].pop("id"), again["episode"].pop("id")
    assert again == doc and len(doc["frames"]) == 40


def test_upgrading_an_old_database_keeps_every_row_on_postgres(engine, revision_0001):
    with engine.begin() as c:
        c.execute(text("DROP SCHEMA public CASCADE"))
        c.execute(text("CREATE SCHEMA public"))
    revision_0001.fill(engine)
    init_db(engine)
    assert revision_0001.counts(engine) == revision_0001.rows


def test_every_migration_downgrades_and_the_chain_upgrades_again_on_postgres(engine, downgrade_db):
    downgrade_db(engine)
    assert set(inspect(engine).get_table_names()) <= {"alembic_version"}
    init_db(engine)
    with engine.connect() as c:
        assert (
            compare_metadata(MigrationContext.configure(c, opts={"compare_type": True}), SQLModel.metadata)
            == []
        )
