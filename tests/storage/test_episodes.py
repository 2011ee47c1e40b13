"""Episodes and their event log: round trips, batching, payload hygiene, and a killed writer."""

from __future__ import annotations

import dataclasses
import math
import os
import signal
import subprocess
import sys
from dataclasses import dataclass
from typing import ClassVar

import numpy as np
import pytest
from sqlalchemy import text
from sqlmodel import Session

from app.errors import InvalidInputError, StorageError, UnknownNameError
from app.storage import (
    EventLog,
    append_events,
    create_engine_for,
    create_user,
    finish_episode,
    get_episode,
    init_db,
    list_episodes,
    load_episode,
    memory_engine,
    read_events,
    start_episode,
)


@dataclass(frozen=True)
class Shown:  # stands in for the engine's frozen events
    t: float
    line: str
    text: str = ""
    kind: ClassVar[str] = "request_shown"

    def to_payload(self):
        return dataclasses.asdict(self)


@dataclass(frozen=True)
class Finished(Shown):
    kind: ClassVar[str] = "episode_finished"


@pytest.fixture
def engine():
    return memory_engine()


def test_episode_round_trip_with_events_in_order(engine):
    with Session(engine) as s:
        u = create_user(s, "ann")
        ep = start_episode(s, u, "hat", "paper", seed=4, info={"robot": "baxter", "speed_ratio": 0.3})
        append_events(s, ep.id, [(1, 0.5, "b", {"n": 2}), (0, 0.0, "a", {"n": 1})])
        append_events(s, ep.id, [(2, 1.25, "c", {"nested": {"xs": [1.0, 2.0]}})])
        finish_episode(s, ep.id, "success", n_requests=2, duration_s=31.5)
    with Session(engine) as s:
        rec = load_episode(s, ep.id)
        assert [e.kind for e in rec.events] == ["a", "b", "c"] and [e.t for e in rec.events] == [
            0.0,
            0.5,
            1.25,
        ]
        assert rec.events[2].payload == {"nested": {"xs": [1.0, 2.0]}}
        assert (rec.episode.outcome, rec.episode.n_requests, rec.episode.duration_s) == ("success", 2, 31.5)
        assert rec.episode.info["robot"] == "baxter" and rec.episode.finished is not None
        assert [e.kind for e in read_events(s, ep.id, kinds=["b"])] == ["b"]
        assert [x.id for x in list_episodes(s, "ann")] == [ep.id]


def test_event_log_sink_numbers_and_batches_engine_events(engine):
    with Session(engine) as s:
        ep = start_episode(s, create_user(s, "ann"), "hat", "fewest-requests")
    log = EventLog(lambda: Session(engine), ep.id, batch_size=3)
    for i in range(4):
        log(Shown(t=float(i), line="A1.8", text=f"request {i}"))
    with Session(engine) as s:
        assert len(read_events(s, ep.id)) == 3  # one full batch written, one event buffered
    log(Finished(t=9.0, line="A1.2"))  # finishing flushes by itself
    with Session(engine) as s:
        events = read_events(s, ep.id)
    assert [e.seq for e in events] == [0, 1, 2, 3, 4]
    assert events[-1].kind == "episode_finished" and events[1].payload["text"] == "request 1"


def test_payloads_become_plain_json(engine):
    with Session(engine) as s:
        ep = start_episode(s, create_user(s, "ann"), "hat", "paper")
        append_events(
            s, ep.id, [(0, 0.0, "x", {"a": np.arange(3), "b": np.float32(0.5), "c": math.nan, "d": (1, 2)})]
        )
        (e,) = read_events(s, ep.id)
    assert e.payload == {"a": [0, 1, 2], "b": 0.5, "c": None, "d": [1, 2]}


def test_bad_events_are_rejected_with_their_name(engine):
    with Session(engine) as s:
        ep = start_episode(s, create_user(s, "ann"), "hat", "paper")
        with pytest.raises(InvalidInputError, match="event 0 .x.: cannot store a object"):
            append_events(s, ep.id, [(0, 0.0, "x", {"o": object()})])
        with pytest.raises(InvalidInputError, match="finite time"):
            append_events(s, ep.id, [(0, math.inf, "x", {})])
        with pytest.raises(UnknownNameError):
            get_episode(s, 999)
        with pytest.raises(UnknownNameError, match="ann"):
            start_episode(s, "nobody", "hat", "paper")
    with pytest.raises(InvalidInputError):
        EventLog(lambda: Session(engine), ep.id, batch_size=0)


WRITER = """
import sys
from sqlmodel import Session
from app.storage import EventLog, create_engine_for, create_user, start_episode
engine = create_engine_for(sys.argv[1])
with Session(engine) as s:
    ep = start_episode(s, create_user(s, "ann"), "hat", "paper")
log = EventLog(lambda: Session(engine), ep.id)
i = 0
while True:
    log.append("tick", i * 0.1, {"i": i, "pad": "x" * 200})
    print(i, flush=True)  # after the commit: this event is stored
    i += 1
"""


def test_a_killed_writer_loses_nothing_committed_and_never_the_file(tmp_path):
    url = f"sqlite:///{tmp_path / 'ep.sqlite'}"
    init_db(create_engine_for(url))
    proc = subprocess.Popen(
        [sys.executable, "-c", WRITER, url], stdout=subprocess.PIPE, text=True, start_new_session=True
    )
    try:
        last = -1
        assert proc.stdout is not None
        for line in proc.stdout:
            last = int(line)
            if last >= 150:
                break
        os.kill(proc.pid, signal.SIGKILL)
    finally:
        proc.kill()
        proc.wait(timeout=30)
    assert proc.returncode == -signal.SIGKILL and last >= 150
    engine = create_engine_for(url)
    with engine.connect() as c:
        assert c.execute(text("PRAGMA integrity_check")).scalar() == "ok"
    with Session(engine) as s:
        (ep,) = list_episodes(s)
        seqs = [e.seq for e in read_events(s, ep.id)]
    assert len(seqs) >= last + 1  # everything reported committed is there
    assert seqs == list(range(len(seqs)))  # in order, no gaps, nothing half-written


def test_event_log_keeps_events_through_a_database_outage(engine):
    with Session(engine) as s:
        eid = start_episode(s, create_user(s, "ann"), "hat", "paper").id
    down = create_engine_for("postgresql+psycopg2://u:pw@127.0.0.1:1/none")  # nothing listens there
    target = {"engine": down}
    errors = []
    log = EventLog(lambda: Session(target["engine"]), eid, on_error=errors.append)
    for i in range(3):
        log(Shown(t=float(i), line="A1.8"))
    assert log.pending == 3 and len(errors) == 3 and "127.0.0.1" in str(errors[0])
    assert "pw" not in str(errors[0])
    target["engine"] = engine  # the database is back
    log(Finished(t=3.0, line="A1.2"))
    assert log.pending == 0
    with Session(engine) as s:
        assert [e.seq for e in read_events(s, eid)] == [0, 1, 2, 3]
    strict = EventLog(lambda: Session(down), eid)
    with pytest.raises(StorageError, match="logging events failed"):
        strict(Shown(t=0.0, line="A1.8"))
    with pytest.raises(InvalidInputError, match="cannot store"):
        log.append("x", 0.0, {"o": object()})  # a bad payload fails at once, never blocks the buffer
    assert log.pending == 0


def test_a_resumed_event_log_continues_the_numbering(engine):
    with Session(engine) as s:
        eid = start_episode(s, create_user(s, "ann"), "hat", "paper").id
    first = EventLog(lambda: Session(engine), eid)
    first(Shown(t=0.0, line="A1.8"))
    first(Shown(t=1.0, line="A1.8"))
    again = EventLog(lambda: Session(engine), eid)  # e.g. after the app restarted
    again(Shown(t=2.0, line="A1.8"))
    with Session(engine) as s:
        assert [e.seq for e in read_events(s, eid)] == [0, 1, 2]
