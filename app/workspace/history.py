"""A user's history: every change of their limits and record (who, when, before -> after,
why), its CSV export, and the data of the therapist's plots (confidence of each constraint
over the user's episodes; requests per episode).
"""

from __future__ import annotations

import csv
import io
from dataclasses import dataclass
from datetime import datetime
from typing import Any

from sqlmodel import Session, col, select

from app.auth.service import aware
from app.learning.constraints import Constraint
from app.storage import audit
from app.storage.episodes import list_episodes
from app.storage.models import ConstraintEdit, ConstraintRow, User
from app.storage.repository import get_user, storage_op


@dataclass(frozen=True)
class HistoryRow:
    """One change, as a person reads it."""

    when: datetime
    who: str
    what: str
    """The constraint as it is (``head.x > 0.900``) or ``user record``."""
    before: str
    after: str
    why: str
    episode_id: int | None = None
    constraint_uid: str = ""


CSV_FIELDS = ("when", "who", "what", "before", "after", "why", "episode_id", "constraint_uid")


def _state(d: dict[str, Any] | None) -> str:
    if d is None:
        return "-"
    c = Constraint.from_dict(d)
    flags = [f"Ns {c.ns}", f"Nf {c.nf}", c.source]
    if c.locked:
        flags.append("locked")
    if c.conf0 is not None:
        flags.append(f"conf0 {c.conf0:.2f}")
    if c.note:
        flags.append(f"note: {c.note}")
    return f"{c.text} ({', '.join(flags)})"


def _record(d: dict[str, Any] | None) -> str:
    return "-" if not d else ", ".join(f"{k} {v}" for k, v in d.items())


@storage_op("reading a user's history")
def user_history(session: Session, user: User | int | str, people_only: bool = False) -> list[HistoryRow]:
    """Every change of the user's constraints (the learner's too unless ``people_only``) and of
    their record, oldest first."""
    u = user if isinstance(user, User) else get_user(session, user)
    q = (
        select(ConstraintEdit, ConstraintRow)
        .join(ConstraintRow, col(ConstraintRow.id) == col(ConstraintEdit.constraint_id))
        .where(ConstraintRow.user_id == u.id)
        .order_by(col(ConstraintEdit.id))
    )
    rows = []
    for e, c in session.exec(q):
        if people_only and e.who == "learner":
            continue
        now = f"{c.part}.{c.axis} {c.op} {c.bound:.3f}" + (" (removed)" if c.deleted else "")
        rows.append(
            HistoryRow(
                aware(e.when), e.who, now, _state(e.before), _state(e.after), e.why, e.episode_id, c.uid
            )
        )
    for a in audit.events(session, actions=("user_edit", "user_add"), target=f"user:{u.id}"):
        rows.append(
            HistoryRow(aware(a.when), a.who, "user record", _record(a.before), _record(a.after), a.detail)
        )
    rows.sort(key=lambda r: r.when)
    return rows


def history_csv(rows: list[HistoryRow]) -> str:
    """The history as CSV (UTC ISO times), one header line then one line per change."""
    out = io.StringIO()
    w = csv.writer(out, lineterminator="\n")
    w.writerow(CSV_FIELDS)
    for r in rows:
        w.writerow(
            [
                r.when.isoformat(timespec="seconds"),
                r.who,
                r.what,
                r.before,
                r.after,
                r.why,
                "" if r.episode_id is None else r.episode_id,
                r.constraint_uid,
            ]
        )
    return out.getvalue()


@dataclass(frozen=True)
class Series:
    """One line of a plot: y over the user's episodes 1..N (None where it did not exist)."""

    label: str
    episodes: tuple[int, ...]
    """1-based episode numbers of the user."""
    values: tuple[float | None, ...]
    key: str = ""


@storage_op("reading a user's history")
def confidence_series(session: Session, user: User | int | str, initial: float = 1.0) -> list[Series]:
    """conf = Ns / (Ns + Nf) of each constraint at the end of each of the user's episodes.

    A change stored with an episode counts at that episode; one made between episodes
    (a therapist's) at the last episode started before it.
    """
    u = user if isinstance(user, User) else get_user(session, user)
    eps = list_episodes(session, u.id)
    index = {e.id: i for i, e in enumerate(eps)}
    starts = [aware(e.started) for e in eps]
    q = (
        select(ConstraintEdit, ConstraintRow)
        .join(ConstraintRow, col(ConstraintRow.id) == col(ConstraintEdit.constraint_id))
        .where(ConstraintRow.user_id == u.id)
        .order_by(col(ConstraintEdit.id))
    )
    per: dict[str, list[tuple[int, dict[str, Any] | None]]] = {}
    labels: dict[str, str] = {}
    for e, c in session.exec(q):
        k = index.get(e.episode_id, sum(1 for s in starts if s <= aware(e.when)) - 1)
        per.setdefault(c.uid, []).append((k, e.after))
        labels[c.uid] = f"{c.part}.{c.axis} {c.op}"
    out = []
    for uid, changes in per.items():
        values: list[float | None] = []
        state: dict[str, Any] | None = None
        j = 0
        for k in range(len(eps)):
            while j < len(changes) and changes[j][0] <= k:
                state = changes[j][1]
                j += 1
            values.append(None if state is None else Constraint.from_dict(state).confidence(initial))
        out.append(Series(labels[uid], tuple(range(1, len(eps) + 1)), tuple(values), uid))
    return out


@storage_op("reading a user's history")
def requests_series(session: Session, user: User | int | str) -> Series:
    """Repositioning requests in each of the user's episodes (the paper's Fig. 4 measure)."""
    u = user if isinstance(user, User) else get_user(session, user)
    eps = list_episodes(session, u.id)
    return Series(
        "requests per episode",
        tuple(range(1, len(eps) + 1)),
        tuple(float(e.n_requests) for e in eps),
        "requests",
    )
