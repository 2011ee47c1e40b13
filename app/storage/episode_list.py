"""The episode browser's list: one summary row per episode, filtered, newest first.

A summary is read from the episode rows (and, for interrupted episodes, one
grouped query over their events), never from the frames: listing a year of
episodes stays cheap. An episode with no outcome was cut off (the app or a
batch run was killed before it finished) and lists as ``"interrupted"``, as
does one that start-up has already marked so; its duration and requests are
then those of its last stored events.
"""

from __future__ import annotations

import socket
from dataclasses import dataclass
from datetime import UTC, date, datetime, time, timedelta
from typing import Any

from sqlalchemy import case, func, or_
from sqlmodel import Session, col, select

from app.engine.vocabulary import INTERRUPTED, OUTCOMES
from app.errors import InvalidInputError
from app.storage.episodes import alive
from app.storage.models import EpisodeRow, EventRow, FrameChunk, User, row_id
from app.storage.repository import _user, storage_op

RECORDING = "recording"
"""Listed for an episode still being recorded (its writer is alive on this host): not yet an outcome."""
KNOWN_OUTCOMES: tuple[str, ...] = (*OUTCOMES, INTERRUPTED)
"""What the outcome filter offers: the engine's outcomes, and an episode that never finished."""


@dataclass(frozen=True)
class EpisodeSummary:
    """What the episode browser shows of one episode."""

    id: int
    user: str
    task: str
    policy: str
    started: datetime
    """Wall clock (UTC) at the start."""
    outcome: str
    """The engine's outcome, or ``"interrupted"`` for an episode that never finished."""
    n_requests: int
    duration_s: float
    """[s] episode time (for an interrupted episode: up to its last stored event)."""
    source: str
    """"simulated", "live" or "recording"."""

    @property
    def interrupted(self) -> bool:
        return self.outcome == INTERRUPTED

    def to_json(self) -> dict[str, Any]:
        return {
            "id": self.id,
            "user": self.user,
            "task": self.task,
            "policy": self.policy,
            "started": self.started.isoformat(),
            "outcome": self.outcome,
            "requests": self.n_requests,
            "duration_s": round(self.duration_s, 3),
            "source": self.source,
        }


def parse_day(text: str | date | None, what: str) -> date | None:
    """A day from ``YYYY-MM-DD`` (None stays None)."""
    if text is None or isinstance(text, date):
        return text
    try:
        return date.fromisoformat(text)
    except ValueError:
        raise InvalidInputError(f"{what} must be a date YYYY-MM-DD; got {text!r}") from None


@storage_op("listing episodes")
def list_summaries(
    session: Session,
    user: str | int | None = None,
    task: str | None = None,
    outcome: str | None = None,
    since: str | date | None = None,
    until: str | date | None = None,
    limit: int | None = None,
) -> list[EpisodeSummary]:
    """Episodes newest first, filtered by user, task, outcome and start day (both ends inclusive)."""
    q = select(EpisodeRow, User.name).join(User, col(User.id) == col(EpisodeRow.user_id))
    if user is not None:
        q = q.where(EpisodeRow.user_id == _user(session, user).id)
    if task is not None:
        q = q.where(EpisodeRow.task == task)
    if outcome is not None:
        _check_outcome(session, outcome)
        if outcome == INTERRUPTED:
            q = q.where(or_(col(EpisodeRow.outcome).is_(None), col(EpisodeRow.outcome) == INTERRUPTED))
        else:
            q = q.where(EpisodeRow.outcome == outcome)
    lo, hi = parse_day(since, "--since"), parse_day(until, "--until")
    if lo is not None:
        q = q.where(col(EpisodeRow.started) >= datetime.combine(lo, time(), UTC))
    if hi is not None:
        q = q.where(col(EpisodeRow.started) < datetime.combine(hi + timedelta(days=1), time(), UTC))
    q = q.order_by(col(EpisodeRow.started).desc(), col(EpisodeRow.id).desc())
    if limit is not None:
        q = q.limit(limit)
    rows = list(session.exec(q))
    cut = [row_id(ep) for ep, _ in rows if ep.outcome in (None, INTERRUPTED)]
    tails = _event_tails(session, cut)
    return [_summary(ep, name, tails.get(row_id(ep))) for ep, name in rows]


def _check_outcome(session: Session, outcome: str) -> None:
    stored = {o for (o,) in session.execute(select(EpisodeRow.outcome).distinct()) if o}
    valid = sorted(set(KNOWN_OUTCOMES) | stored)
    if outcome not in valid:
        raise InvalidInputError(f"unknown outcome {outcome!r} (valid: {', '.join(valid)})")


def _event_tails(session: Session, ids: list[int]) -> dict[int, tuple[float, int]]:
    """episode id -> (time stored [s], requests shown) for the given episodes.

    The time stored is the later of the last event's and the span of the recorded frames
    (a killed run may have written frames after its last batch of events).
    """
    if not ids:
        return {}
    shown = func.sum(case((col(EventRow.kind) == "request_shown", 1), else_=0))
    q = (
        select(EventRow.episode_id, func.max(EventRow.t), shown)
        .where(col(EventRow.episode_id).in_(ids))
        .group_by(col(EventRow.episode_id))
    )
    out = {int(e): (float(t or 0.0), int(n or 0)) for e, t, n in session.execute(q)}
    spans = (
        select(FrameChunk.episode_id, func.max(FrameChunk.t1) - func.min(FrameChunk.t0))
        .where(col(FrameChunk.episode_id).in_(ids))
        .group_by(col(FrameChunk.episode_id))
    )
    for e, span in session.execute(spans):
        t, n = out.get(int(e), (0.0, 0))
        out[int(e)] = (max(t, float(span or 0.0)), n)
    return out


def _being_recorded(ep: EpisodeRow) -> bool:
    """No outcome yet, and its recorder is a live process of this host: the episode is still going on."""
    rec = (ep.info or {}).get("recorder") or {}
    pid = rec.get("pid")
    return (
        ep.outcome is None
        and ep.finished is None
        and rec.get("host") == socket.gethostname()
        and isinstance(pid, int)
        and alive(pid)
    )


def _summary(ep: EpisodeRow, user: str, tail: tuple[float, int] | None) -> EpisodeSummary:
    outcome = RECORDING if _being_recorded(ep) else ep.outcome or INTERRUPTED
    duration, requests = ep.duration_s, ep.n_requests
    if outcome in (INTERRUPTED, RECORDING) and tail is not None:
        duration = duration if duration is not None else tail[0]
        requests = requests or tail[1]
    return EpisodeSummary(
        id=row_id(ep),
        user=user,
        task=ep.task,
        policy=ep.policy,
        started=ep.started if ep.started.tzinfo else ep.started.replace(tzinfo=UTC),
        outcome=outcome,
        n_requests=int(requests),
        duration_s=float(duration or 0.0),
        source=ep.source,
    )


@storage_op("reading an episode")
def summary_of(session: Session, episode_id: int) -> EpisodeSummary:
    from app.storage.episodes import get_episode

    ep = get_episode(session, episode_id)
    user = session.get(User, ep.user_id)
    tail = _event_tails(session, [episode_id]).get(episode_id) if ep.outcome in (None, INTERRUPTED) else None
    return _summary(ep, user.name if user else "?", tail)
