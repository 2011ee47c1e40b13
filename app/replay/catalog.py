"""What the episode browser reads: episode summaries, filter choices, and replays (no viser).

One :class:`EpisodeCatalog` per database; every call opens its own short
session, so browsers on their own threads can share it. Reading never writes:
a replay cannot disturb a live episode being recorded into the same database.
"""

from __future__ import annotations

from dataclasses import dataclass

from sqlalchemy.engine import Engine
from sqlmodel import Session, select

from app.replay.loader import EpisodeReplay
from app.storage.episode_list import KNOWN_OUTCOMES, EpisodeSummary, list_summaries
from app.storage.models import EpisodeRow, User


@dataclass(frozen=True)
class Filters:
    """The browser's filters; None or "" means any."""

    user: str | None = None
    task: str | None = None
    outcome: str | None = None
    since: str | None = None
    """YYYY-MM-DD (UTC), inclusive."""
    until: str | None = None


class EpisodeCatalog:
    def __init__(self, engine: Engine):
        self.engine = engine

    def session(self) -> Session:
        return Session(self.engine, expire_on_commit=False)

    def episodes(self, f: Filters = Filters(), limit: int = 200) -> list[EpisodeSummary]:
        """Newest first; bad filters raise InvalidInputError saying what is valid."""
        with self.session() as s:
            return list_summaries(
                s, f.user or None, f.task or None, f.outcome or None, f.since or None, f.until or None, limit
            )

    def choices(self) -> dict[str, list[str]]:
        """Users, tasks and outcomes to offer in the filters."""
        with self.session() as s:
            users = [n for (n,) in s.execute(select(User.name).order_by(User.name))]
            tasks = sorted({t for (t,) in s.execute(select(EpisodeRow.task).distinct())})
            stored = {o for (o,) in s.execute(select(EpisodeRow.outcome).distinct()) if o}
        return {"user": users, "task": tasks, "outcome": sorted(stored | set(KNOWN_OUTCOMES))}

    def open(self, episode_id: int) -> EpisodeReplay:
        with self.session() as s:
            return EpisodeReplay(s, episode_id)
