"""The one episode recorder of the live app and ``simulate``: episode row, events, frames, learning.

An episode is stored as: an episode row (:class:`~app.storage.models.EpisodeRow`),
its events (an :class:`~app.storage.episodes.EventLog` that writes in batches),
its skeleton frames (a :class:`~app.storage.frames.FrameRecorder`), and at the
end the outcome and the learner's constraint changes. A user's constraints are
read at the start, so learning carries over between episodes.

Two ways to fail: ``strict`` (batch runs) raises the storage error; otherwise
(the live app) nothing raises, the problem becomes :attr:`Recorder.warning`
(shown to the operator) and the episode goes on unrecorded.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable
from typing import Any

from sqlalchemy.engine import Engine
from sqlalchemy.exc import SQLAlchemyError
from sqlmodel import Session

from app.errors import DressingError
from app.learning.constraints import ConstraintModel
from app.storage import episodes as ep_store
from app.storage import repository as repo
from app.storage.db import create_engine_for, init_db, safe_url
from app.storage.frames import FrameRecorder

EVENT_BATCH = 20  # events per transaction (the finish event flushes at once)
STORAGE_ERRORS = (DressingError, SQLAlchemyError, OSError)


class Recorder:
    """One database of episodes; ``warning`` says what went wrong, if anything (not strict)."""

    def __init__(self, url: str | Engine | None = None, strict: bool = False) -> None:
        self.strict = strict
        self.warning = ""
        """The last storage problem, in words for the operator ("" when all is well)."""
        self.engine: Engine | None = None
        if isinstance(url, Engine):
            self.where = safe_url(url.url)
        else:
            self.where = "db/dressing.sqlite" if url is None else safe_url(url)
        try:
            engine = url if isinstance(url, Engine) else create_engine_for(url)
            init_db(engine)
            self.engine = engine
        except STORAGE_ERRORS as e:
            self._fail("cannot open the database", e)

    @property
    def available(self) -> bool:
        return self.engine is not None

    def _fail(self, what: str, e: Exception) -> None:
        if self.strict:
            raise e
        self.warning = f"Storage: {what} ({self.where}): {e}. Episodes are not being recorded."

    def session(self) -> Session:
        return Session(self.engine)

    def guard(self, what: str, fn: Callable, *args, default=None):
        """``fn(*args)``; a storage error is raised (strict) or becomes the warning and ``default``."""
        if self.engine is None:
            return default
        try:
            return fn(*args)
        except STORAGE_ERRORS as e:
            self._fail(what, e)
            return default

    # --- users -----------------------------------------------------------------------------

    def user(self, name: str, height_m: float | None, seated: bool, notes: str = "") -> int | None:
        """The row id of the user named ``name``, created if new; None on failure."""

        def find_or_create() -> int:
            with self.session() as s:
                u = repo.find_user(s, name) or repo.create_user(s, name, height_m, seated, notes=notes)
                return int(u.id)  # type: ignore[arg-type]

        return self.guard("cannot read the user", find_or_create)

    def user_for_profile(self, profile, name: str | None = None) -> int | None:
        """The user row of a simulated person (named after the profile unless ``name``)."""
        return self.user(
            name or profile.name,
            profile.height_m,
            profile.seated,
            notes=f"simulated user from profile {profile.name}",
        )

    def constraints(self, user_id: int | None) -> ConstraintModel | None:
        """The user's stored constraints; None without a database or on failure."""
        if user_id is None:
            return None

        def load() -> ConstraintModel:
            with self.session() as s:
                return repo.load_constraint_model(s, user_id)

        return self.guard("cannot read the user's constraints", load)

    # --- episodes --------------------------------------------------------------------------

    def start(
        self,
        user_id: int | None,
        task: str,
        policy: str,
        seed: int,
        info: dict[str, Any] | None = None,
        simulated: bool = True,
        event_batch: int = EVENT_BATCH,
    ) -> EpisodeRecording:
        """A recording of a new episode (one that records nothing if the database failed)."""
        if self.engine is None or user_id is None:
            return EpisodeRecording(self, None, None)

        def begin() -> int:
            with self.session() as s:
                row = ep_store.start_episode(s, user_id, task, policy, seed, simulated=simulated, info=info)
                return int(row.id)  # type: ignore[arg-type]

        eid = self.guard("cannot start an episode record", begin)
        return EpisodeRecording(self, eid, user_id if eid is not None else None, event_batch)

    def save(self, user_id: int, result, policy: str, task: str, learn: bool) -> int | None:
        """A finished trial (its events, frames and, when ``learn``, constraint changes) as one episode."""
        rec = self.start(
            user_id,
            task,
            policy,
            result.seed,
            {"case": result.case, "profile": result.user},
            event_batch=10_000,
        )
        for kind, t, payload in result.events:
            rec.event_payload(kind, t, payload)
        for f in result.frames:
            rec.frame(f)
        rec.finish(
            result.outcome,
            result.requests,
            result.duration_s,
            result.changes if learn else (),
            on_conflict="raise",
        )
        return rec.episode_id


class EpisodeRecording:
    """Sinks for one episode's events and frames, and :meth:`finish` to close the record."""

    def __init__(
        self, recorder: Recorder, episode_id: int | None, user_id: int | None, event_batch: int = EVENT_BATCH
    ) -> None:
        self.recorder, self.episode_id, self.user_id = recorder, episode_id, user_id
        self.finished = False
        self._log: ep_store.EventLog | None = None
        self._frames: FrameRecorder | None = None
        if episode_id is not None:
            on_error = None if recorder.strict else (lambda e: recorder._fail("cannot write the episode", e))
            self._log = ep_store.EventLog(recorder.session, episode_id, event_batch, on_error=on_error)
            self._frames = FrameRecorder(recorder.session, episode_id, on_error=on_error)

    @property
    def sinks(self) -> tuple[Callable, ...]:
        return () if self._log is None else (self.event,)

    @property
    def frame_sinks(self) -> tuple[Callable, ...]:
        return () if self._frames is None else (self.frame,)

    def event(self, event) -> None:
        if self._log is not None:
            self.recorder.guard("cannot write an event", self._log, event)

    def event_payload(self, kind: str, t: float, payload: dict) -> None:
        if self._log is not None:
            self.recorder.guard("cannot write an event", self._log.append, kind, t, payload)

    def frame(self, frame) -> None:
        if self._frames is not None:
            self.recorder.guard("cannot write a frame", self._frames.add, frame)

    def finish(
        self,
        outcome: str,
        n_requests: int,
        duration_s: float,
        changes: Iterable = (),
        on_conflict: str = "keep_theirs",
    ) -> ConstraintModel | None:
        """Flush, store the outcome and the constraint changes; the model as stored (None on failure)."""
        if self.finished or self.episode_id is None:
            self.finished = True
            return None
        self.finished = True
        eid, uid, changes = self.episode_id, self.user_id, list(changes)
        self.recorder.guard("cannot write the events", self._log.flush)  # type: ignore[union-attr]
        self.recorder.guard("cannot write the frames", self._frames.flush)  # type: ignore[union-attr]

        def close() -> ConstraintModel:
            with self.recorder.session() as s:
                ep_store.finish_episode(s, eid, outcome, n_requests, duration_s)
                if changes:
                    repo.save_constraint_changes(s, uid, changes, episode_id=eid, on_conflict=on_conflict)  # type: ignore[arg-type]
                return repo.load_constraint_model(s, uid)  # type: ignore[arg-type]

        return self.recorder.guard("cannot close the episode record", close)
