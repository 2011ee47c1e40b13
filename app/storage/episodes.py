"""Episodes and their event log: start, append in batches, finish, read back for replay.

Events are stored generically as ``(seq, t, kind, payload JSON)``: anything
with a ``kind`` and a ``to_payload()`` (the engine's frozen events) can be
logged, and replay rebuilds them from the payload. Each batch is one
transaction: with SQLite in WAL mode a killed process loses at most the batch
being written, never what was committed, and never the file.

Crash consistency: an episode is marked finished (:func:`finish_episode`)
only after all its events and frames are committed, and the finish records
how many there are (``info["recorded"]``), so a reader can tell a complete
record. An episode whose process died before that stays unfinished; the next
start of the app or of ``simulate`` on that database marks it
``interrupted`` (:func:`mark_interrupted`), knowing from ``info["recorder"]``
(host and process id, written by :func:`start_episode`) that its writer is
gone.
"""

from __future__ import annotations

import math
import os
import socket
from collections.abc import Callable, Iterable
from dataclasses import dataclass
from typing import Any

import numpy as np
from sqlalchemy import func, update
from sqlmodel import Session, col, select

from app.engine.vocabulary import INTERRUPTED
from app.errors import InvalidInputError, StorageError, UnknownNameError
from app.skeleton import SkeletonFrame
from app.storage.batch import BatchWriter
from app.storage.frames import read_frames
from app.storage.models import EVENTS, EpisodeRow, EventRow, User, row_id, utcnow
from app.storage.repository import _user, storage_op

SOURCES = ("simulated", "live", "recording")
"""Where an episode's person was: the simulated user, a live tracker, or a recorded file."""
EventTuple = tuple[int, float, str, dict[str, Any]]


@storage_op("starting an episode")
def start_episode(
    session: Session,
    user: User | int | str,
    task: str,
    policy: str,
    seed: int = 0,
    simulated: bool = True,
    info: dict[str, Any] | None = None,
    source: str = "simulated",
) -> EpisodeRow:
    """A new episode row; ``source`` says where the person's frames come from (:data:`SOURCES`)."""
    if source not in SOURCES:
        raise InvalidInputError(f"unknown episode source {source!r} (valid: {', '.join(SOURCES)})")
    ep = EpisodeRow(
        user_id=row_id(_user(session, user)),
        task=task,
        policy=policy,
        seed=seed,
        simulated=simulated,
        source=source,
        info=_json_ready({**(info or {}), "recorder": recorder_id()}, "episode info"),
    )
    session.add(ep)
    session.commit()
    session.refresh(ep)
    return ep


@storage_op("logging events")
def append_events(session: Session, episode_id: int, events: Iterable[EventTuple]) -> int:
    """Store ``(seq, t, kind, payload)`` events in one transaction; returns how many."""
    rows = []
    for seq, t, kind, payload in events:
        if not kind or not math.isfinite(float(t)):
            raise InvalidInputError(f"event {seq} needs a kind and a finite time; got {kind!r}, {t!r}")
        payload = _json_ready(payload, f"event {seq} ({kind})")
        rows.append(
            {"episode_id": episode_id, "seq": int(seq), "t": float(t), "kind": kind, "payload": payload}
        )
    if rows:
        session.connection().execute(EVENTS.insert(), rows)  # Core executemany: no ORM bookkeeping
    session.commit()
    return len(rows)


@storage_op("finishing an episode")
def finish_episode(
    session: Session,
    episode_id: int,
    outcome: str,
    n_requests: int,
    duration_s: float,
    recorded: dict[str, int] | None = None,
) -> EpisodeRow:
    """Mark the episode finished; call it only once its events and frames are committed.

    ``recorded`` (``{"events": n, "frames": n}``) is kept in ``info["recorded"]``:
    what a complete record of this episode holds.
    """
    ep = get_episode(session, episode_id)
    ep.finished, ep.outcome, ep.n_requests, ep.duration_s = utcnow(), outcome, n_requests, duration_s
    if recorded is not None:
        ep.info = {**ep.info, "recorded": {k: int(v) for k, v in recorded.items()}}
    session.add(ep)
    session.commit()
    session.refresh(ep)
    return ep


def recorder_id() -> dict[str, Any]:
    """Who writes an episode: this host and process."""
    return {"host": socket.gethostname(), "pid": os.getpid()}


def alive(pid: int) -> bool:
    """Whether process ``pid`` of this host runs (this process included)."""
    if pid == os.getpid():
        return True
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:  # someone else's live process
        return True
    return True


@storage_op("marking interrupted episodes")
def mark_interrupted(session: Session) -> int:
    """Mark episodes whose writer died before finishing them ``interrupted``; returns how many.

    One UPDATE (the episodes are not loaded): an unfinished episode without an
    outcome whose recorder ran on this host in a process that no longer exists,
    or that names no recorder (written before recorders were named). Episodes
    of live processes, and of other hosts (whose processes cannot be checked
    from here), are left alone: the next start on their host marks them.
    """
    info = col(EpisodeRow.info)
    host, pid = info["recorder"]["host"].as_string(), info["recorder"]["pid"].as_integer()
    open_ = (col(EpisodeRow.finished).is_(None), col(EpisodeRow.outcome).is_(None))
    here = select(pid).where(*open_, host == socket.gethostname()).distinct()
    dead = [p for p in session.exec(here) if p is not None and not alive(int(p))]
    whose = (host == socket.gethostname()) & pid.in_(dead) if dead else None
    nameless = host.is_(None)
    stmt = update(EpisodeRow).where(*open_, nameless if whose is None else (whose | nameless))
    n = session.connection().execute(stmt.values(outcome=INTERRUPTED)).rowcount
    session.commit()
    return int(n or 0)


@storage_op("reading episodes")
def get_episode(session: Session, episode_id: int) -> EpisodeRow:
    ep = session.get(EpisodeRow, episode_id)
    if ep is None:
        newest = session.exec(select(EpisodeRow.id).order_by(col(EpisodeRow.id).desc()).limit(10))
        raise UnknownNameError("episode", episode_id, [str(i) for i in newest] or ["none stored"])
    return ep


@storage_op("reading episodes")
def list_episodes(session: Session, user: User | int | str | None = None) -> list[EpisodeRow]:
    """Episodes (of one user, or all), oldest first."""
    q = select(EpisodeRow)
    if user is not None:
        q = q.where(EpisodeRow.user_id == _user(session, user).id)
    return list(session.exec(q.order_by(col(EpisodeRow.id))))


@dataclass(frozen=True)
class StoredEvent:
    seq: int
    t: float
    """[s] episode time."""
    kind: str
    payload: dict[str, Any]


@dataclass(frozen=True)
class EpisodeRecord:
    """One episode as stored: for replay and review."""

    episode: EpisodeRow
    events: list[StoredEvent]
    """In order of ``seq``."""
    frames: list[SkeletonFrame]
    """Recorded skeleton frames in time order."""


@storage_op("reading events")
def read_events(session: Session, episode_id: int, kinds: Iterable[str] | None = None) -> list[StoredEvent]:
    q = select(EventRow).where(EventRow.episode_id == episode_id)
    if kinds is not None:
        q = q.where(col(EventRow.kind).in_(list(kinds)))
    rows = session.exec(q.order_by(col(EventRow.seq)))
    return [StoredEvent(r.seq, r.t, r.kind, r.payload) for r in rows]


@storage_op("reading an episode")
def load_episode(session: Session, episode_id: int, with_frames: bool = True) -> EpisodeRecord:
    ep = get_episode(session, episode_id)
    frames = read_frames(session, episode_id) if with_frames else []
    return EpisodeRecord(ep, read_events(session, episode_id), frames)


class EventLog(BatchWriter[tuple[float, str, dict[str, Any]]]):
    """An engine sink: writes events in batches of ``batch_size``, numbered in order.

    ``batch_size=1`` (the default) commits every event: a killed process loses
    at most the one being written; ``max_age_s`` (the live app: 0.5 s) commits
    a batch once its first event is that old. Batch runs can buffer more; call
    :meth:`flush` (or :meth:`close`) at the end, which ``finish_kinds``
    events trigger by themselves. Numbers continue after the episode's
    stored events (a resumed log goes on), found at the first write. A
    payload that is not plain JSON raises at once (it never blocks the
    buffer); database failures: see :class:`~app.storage.batch.BatchWriter`.
    """

    def __init__(
        self,
        session_factory: Callable[[], Session],
        episode_id: int,
        batch_size: int = 1,
        finish_kinds: tuple[str, ...] = ("episode_finished",),
        on_error: Callable[[StorageError], None] | None = None,
        max_age_s: float | None = None,
    ):
        super().__init__(batch_size, on_error, max_age_s=max_age_s)
        self.session_factory = session_factory
        self.episode_id = episode_id
        self.finish_kinds = finish_kinds
        self.seq = 0
        """Events handed to this log so far."""
        self._next: int | None = None  # number of the next event in the database

    def __call__(self, event: Any) -> None:
        payload = event.to_payload()
        t = float(getattr(event, "t", payload.get("t", 0.0)))
        self.append(event.kind, t, payload)
        if event.kind in self.finish_kinds:
            self.flush()

    def append(self, kind: str, t: float, payload: dict[str, Any]) -> None:
        checked = _json_ready(payload, f"event {self.seq} ({kind})")
        if not kind or not math.isfinite(float(t)):
            raise InvalidInputError(f"event {self.seq} needs a kind and a finite time; got {kind!r}, {t!r}")
        self.seq += 1
        self._push((float(t), kind, checked))

    def _write(self, batch: list[tuple[float, str, dict[str, Any]]]) -> int:
        with self.session_factory() as session:
            if self._next is None:
                self._next = _max_seq(session, self.episode_id) + 1
            n = append_events(session, self.episode_id, [(self._next + i, *e) for i, e in enumerate(batch)])
        self._next += n
        return n


@storage_op("logging events")
def _max_seq(session: Session, episode_id: int) -> int:
    top = session.exec(select(func.max(EventRow.seq)).where(EventRow.episode_id == episode_id)).first()
    return -1 if top is None else int(top)


def _json_ready(payload: dict[str, Any], what: str) -> dict[str, Any]:
    """``payload`` as plain JSON: numpy values become numbers and lists, NaN and inf become None.

    (PostgreSQL rejects NaN in JSON; replay reads None as "unknown".) Anything
    else that JSON cannot hold is an InvalidInputError naming the event.
    """
    if not isinstance(payload, dict):
        raise InvalidInputError(f"{what}: payload must be a dict; got {type(payload).__name__}")
    plain: dict[str, Any] = _plain(payload, what)
    return plain


def _plain(v: Any, what: str) -> Any:
    if isinstance(v, dict):
        return {str(k): _plain(x, what) for k, x in v.items()}
    if isinstance(v, list | tuple | np.ndarray):
        return [_plain(x, what) for x in (v.tolist() if isinstance(v, np.ndarray) else v)]
    if isinstance(v, np.generic):
        v = v.item()
    if isinstance(v, float):
        return v if math.isfinite(v) else None
    if v is None or isinstance(v, str | int | bool):
        return v
    raise InvalidInputError(f"{what}: cannot store a {type(v).__name__} in an event payload ({v!r:.60})")
