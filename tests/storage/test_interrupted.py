"""Crash-consistent recording, in process: events committed by time, a record marked finished only
when complete (with its counts), and episodes whose writer died marked ``interrupted`` at the next start."""

from __future__ import annotations

import socket
import subprocess
import sys

import numpy as np
from sqlmodel import Session

from app.errors import StorageError
from app.session.recorder import EVENT_MAX_AGE_S, Recorder
from app.skeleton import SkeletonFrame
from app.storage import episodes as ep_store
from app.storage import repository as repo
from app.storage.batch import BatchWriter
from app.storage.db import memory_engine
from app.storage.frames import FrameRecorder
from app.storage.models import EpisodeRow


def _dead_pid() -> int:
    p = subprocess.Popen([sys.executable, "-c", "pass"])
    p.wait()
    return p.pid


def _episode(s: Session, uid: int, recorder: dict | None) -> int:
    row = ep_store.start_episode(s, uid, "hat", "paper")
    row.info = {} if recorder is None else {"recorder": recorder}
    s.add(row)
    s.commit()
    return int(row.id)


def test_unfinished_episodes_of_dead_writers_are_marked_interrupted_in_one_update():
    engine = memory_engine()
    here = socket.gethostname()
    with Session(engine) as s:
        uid = int(repo.create_user(s, "ann", 1.7).id)
        dead = _episode(s, uid, {"host": here, "pid": _dead_pid()})
        alive = _episode(s, uid, ep_store.recorder_id())  # this process: still writing
        elsewhere = _episode(s, uid, {"host": here + "-other-robot", "pid": 1})
        nameless = _episode(s, uid, None)  # written before recorders were named
        done = _episode(s, uid, {"host": here, "pid": _dead_pid()})
        ep_store.finish_episode(s, done, "success", 0, 1.0, {"events": 0, "frames": 0})
        assert ep_store.mark_interrupted(s) == 2
        outcome = {e.id: e.outcome for e in ep_store.list_episodes(s)}
    assert outcome == {
        dead: "interrupted",
        alive: None,
        elsewhere: None,
        nameless: "interrupted",
        done: "success",
    }
    with Session(engine) as s:
        assert ep_store.mark_interrupted(s) == 0  # already marked


def test_a_recorder_opening_the_database_marks_them_and_counts(tmp_path):
    url = f"sqlite:///{tmp_path / 'r.sqlite'}"
    first = Recorder(url)
    uid = first.user("ann", 1.7, False)
    with first.session() as s:
        _episode(s, uid, {"host": socket.gethostname(), "pid": _dead_pid()})
    assert Recorder(url).interrupted == 1


class _Items(BatchWriter[int]):
    def __init__(self, clock):
        super().__init__(100, max_age_s=0.5, clock=clock)
        self.stored: list[int] = []

    def _write(self, batch: list[int]) -> int:
        self.stored += batch
        return len(batch)


def test_a_batch_is_written_once_its_first_item_is_half_a_second_old():
    now = [0.0]
    w = _Items(lambda: now[0])
    w._push(1)
    now[0] = 0.3
    w._push(2)
    w.flush_due()
    assert w.stored == [] and w.pending == 2
    now[0] = 0.5
    w.flush_due()  # e.g. from the next frame: no new event needed
    assert w.stored == [1, 2] and w.written == 2 and w.pending == 0


def _frame(t: float) -> SkeletonFrame:
    return SkeletonFrame(t, np.zeros((15, 3)) + [1.0, 0.0, 1.0], "world")


def test_live_events_are_committed_by_time_and_a_finished_record_says_what_it_holds(tmp_path):
    url = f"sqlite:///{tmp_path / 'r.sqlite'}"
    rec = Recorder(url)
    uid = rec.user("ann", 1.7, False)
    recording = rec.start(uid, "hat", "paper", 0)
    recording.event_payload("episode_started", 0.0, {})
    log = recording._log
    log._oldest -= EVENT_MAX_AGE_S  # the event is half a second old by the next frame
    recording.frame(_frame(0.0))
    assert log.written == 1  # committed although no other event came
    for k in range(1, 40):
        recording.frame(_frame(k / 30))
    recording.event_payload("episode_finished", 1.3, {})
    recording.finish("success", 0, 1.3)
    with rec.session() as s:
        row = s.get(EpisodeRow, recording.episode_id)
        assert row.finished is not None and row.info["recorded"] == {"events": 2, "frames": 40}


def test_an_episode_whose_frames_cannot_be_written_is_not_marked_finished(tmp_path, monkeypatch):
    rec = Recorder(f"sqlite:///{tmp_path / 'r.sqlite'}")
    uid = rec.user("ann", 1.7, False)
    recording = rec.start(uid, "hat", "paper", 0)
    for k in range(5):
        recording.frame(_frame(k / 30))

    def down(self, batch):
        raise StorageError("the disk is full")

    monkeypatch.setattr(FrameRecorder, "_write", down)
    recording.finish("success", 0, 0.2)
    assert "5 frames could not be written" in rec.warning
    with rec.session() as s:
        row = s.get(EpisodeRow, recording.episode_id)
        assert row.finished is None and row.outcome is None  # incomplete: never "finished"
