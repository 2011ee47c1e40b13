"""Episodes and their event log: start, append in batches, finish, read back for replay.

Events are stored generically as ``(seq, t, kind, payload JSON)``: anything
with a ``kind`` and a ``to_payload()`` (the engine's frozen events) can be
logged, and replay rebuilds them from the payload. Each batch is one
transaction: with SQLite in WAL mode a killed process loses at most the batch
being written, never what was committed, and never the file.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterable
from dataclasses import dataclass
from typing import Any

import numpy as np
from sqlalchemy import Table, func
from sqlmodel import Session, col, select

from app.errors import InvalidInputError, StorageError, UnknownNameError
from app.skeleton import SkeletonFrame
from app.storage.batch import BatchWriter
from app.storage.frames import read_frames
from app.storage.models import EpisodeRow, EventRow, User, utcnow
from app.storage.repository import _user, storage_op

EventTuple = tuple[int, float, str, dict[str, Any]]
_EVENTS: Table = EventRow.__table__  # type: ignore[attr-defined]


@storage_op("starting an episode")
def start_episode(
    session: Session,
    user: User | int | str,
    task: str,
    policy: str,
    seed: int = 0,
    simulated: bool = True,
    info: dict[str, Any] | None = None,
) -> EpisodeRow:
    ep = EpisodeRow(
        user_id=_user(session, user).id,  # type: ignore[arg-type]
        task=task,
        policy=policy,
        seed=seed,
        simulated=simulated,
        info=_json_ready(info or {}, "episode info"),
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
        session.connection().execute(_EVENTS.insert(), rows)  # Core executemany: no ORM bookkeeping
    session.commit()
    return len(rows)


@storage_op("finishing an episode")
def finish_episode(
    session: Session, episode_id: int, outcome: str, n_requests: int, duration_s: float
) -> EpisodeRow:
    ep = get_episode(session, episode_id)
    ep.finished, ep.outcome, ep.n_requests, ep.duration_s = utcnow(), outcome, n_requests, duration_s
    session.add(ep)
    session.commit()
    session.refresh(ep)
    return ep


@storage_op("reading episodes")
def get_episode(session: Session, episode_id: int) -> EpisodeRow:
    ep = session.get(EpisodeRow, episode_id)
    if ep is None:
        raise UnknownNameError("episode", episode_id, [])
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
    at most the one being written. Batch runs can buffer more; call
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
    ):
        super().__init__(batch_size, on_error)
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
    return _plain(payload, what)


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
