"""The one episode recorder of the live app and ``simulate``: episode row, events, frames, learning.

An episode is stored as: an episode row (:class:`~app.storage.models.EpisodeRow`),
its events (an :class:`~app.storage.episodes.EventLog` that writes in batches),
its skeleton frames (a :class:`~app.storage.frames.FrameRecorder`), and at the
end the outcome and the learner's constraint changes. A user's constraints are
read at the start, so learning carries over between episodes.

Crash consistency (see :mod:`app.storage.episodes`): a live episode's
events are committed at most ``EVENT_MAX_AGE_S`` after they happen and its
frames every ``FRAME_MAX_AGE_S``; the episode is marked finished only after
every event and frame is committed, with their counts; one whose process
died is marked ``interrupted`` when a Recorder next opens the database
(:attr:`Recorder.interrupted` says how many).

Two ways to fail: ``strict`` (batch runs) raises the storage error; otherwise
(the live app) nothing raises, the problem becomes :attr:`Recorder.warning`
(shown to the operator) and the episode goes on unrecorded.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable
from dataclasses import dataclass
from typing import Any, TypeVar, overload

from sqlalchemy.engine import Engine
from sqlalchemy.exc import SQLAlchemyError
from sqlmodel import Session

from app.engine.events import EpisodeEvent
from app.errors import DressingError, StorageError
from app.learning.constraints import ConstraintChange, ConstraintModel
from app.simuser.profile import UserProfile
from app.skeleton import SkeletonFrame
from app.storage import episodes as ep_store
from app.storage import repository as repo
from app.storage import user_settings
from app.storage.db import create_engine_for, init_db, safe_url
from app.storage.frames import FrameRecorder
from app.storage.models import row_id

EVENT_BATCH = 50  # events per transaction at most (the finish event flushes at once)
EVENT_MAX_AGE_S = 0.5  # [s] a live event is committed at most this long after it happened
FRAME_MAX_AGE_S = 2.0  # [s] live frames are committed in chunks of at most this long
STORAGE_ERRORS = (DressingError, SQLAlchemyError, OSError)

T = TypeVar("T")
D = TypeVar("D")


@dataclass(frozen=True)
class UserInfo:
    """A user row as the console lists it."""

    id: int
    name: str
    height_m: float | None
    seated: bool
    notes: str = ""

    @property
    def label(self) -> str:
        h = "" if self.height_m is None else f"{self.height_m:.2f} m"
        return f"{self.name} ({h}{', seated' if self.seated else ''})"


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
        self.interrupted = 0
        """Episodes found unfinished by a dead process at the start, now marked interrupted."""
        try:
            engine = url if isinstance(url, Engine) else create_engine_for(url)
            init_db(engine)
            self.engine = engine
        except STORAGE_ERRORS as e:
            self._fail("cannot open the database", e)
            return
        self.interrupted = self.guard("cannot mark interrupted episodes", self._mark_interrupted, default=0)

    def _mark_interrupted(self) -> int:
        with self.session() as s:
            return ep_store.mark_interrupted(s)

    @property
    def available(self) -> bool:
        return self.engine is not None

    def _fail(self, what: str, e: Exception) -> None:
        if self.strict:
            raise e
        self.warning = f"Storage: {what} ({self.where}): {e}. Episodes are not being recorded."

    def session(self) -> Session:
        return Session(self.engine)

    @overload
    def guard(self, what: str, fn: Callable[..., T], *args: Any) -> T | None: ...

    @overload
    def guard(self, what: str, fn: Callable[..., T], *args: Any, default: D) -> T | D: ...

    def guard(self, what: str, fn: Callable[..., Any], *args: Any, default: Any = None) -> Any:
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
        """The row id of the user named ``name``, created if new; None on failure.

        A user of that name stored with another body is refused (UserConflictError, raised
        when strict, else the warning), never merged: its records are another person's.
        """

        def find_or_create() -> int:
            with self.session() as s:
                if height_m is None:
                    u = repo.find_user(s, name) or repo.create_user(s, name, None, seated, notes=notes)
                else:
                    u = repo.user_for_body(s, name, height_m, seated, notes)
                return row_id(u)

        return self.guard("cannot read the user", find_or_create)

    def create_user(self, name: str, height_m: float | None, seated: bool, notes: str = "") -> int:
        """A new real user; raises InvalidInputError (name taken, bad height) or StorageError."""
        if self.engine is None:
            raise StorageError(f"the database is not available: {self.warning or self.where}")
        with self.session() as s:
            u = repo.create_user(s, name.strip(), height_m, seated, notes=notes)
            return row_id(u)

    def users(self) -> tuple[UserInfo, ...]:
        """Every user in the database, by name ("" on failure: the warning says why)."""

        def read() -> tuple[UserInfo, ...]:
            with self.session() as s:
                rows = sorted(repo.list_users(s), key=lambda u: u.name.lower())
                return tuple(UserInfo(row_id(u), u.name, u.height_m, u.seated, u.notes) for u in rows)

        return self.guard("cannot read the users", read, default=())

    def user_for_profile(self, profile: UserProfile, name: str | None = None) -> int | None:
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

    def teach(self, user_id: int, model: ConstraintModel) -> ConstraintModel | None:
        """Store ``model``'s constraints for the user (those on a part, axis and side it has not got).

        Section 4.2's protocol: the robot is first taught a perfect model of the person.
        """

        def store() -> ConstraintModel:
            have = self.constraints(user_id) or ConstraintModel()
            new = [c for c in model if not have.find(c.part, c.axis, c.op)]
            why = "taught before the trials (section 4.2)"
            changes = [ConstraintChange("inferred", None, c, why) for c in new]
            with self.session() as s:
                return repo.save_constraint_changes(
                    s, user_id, changes, who="simulation: taught (section 4.2)"
                )

        return self.guard("cannot store the taught model", store)

    def stillness_tolerance(self, user_id: int | None) -> float | None:
        """The user's stored stillness tolerance [m]; None: the default, no database, or a failure."""
        if user_id is None:
            return None

        def load() -> float | None:
            with self.session() as s:
                return user_settings.stillness_tolerance(s, user_id)

        return self.guard("cannot read the user's stillness tolerance", load)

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
        source: str = "simulated",
        live: bool = True,
    ) -> EpisodeRecording:
        """A recording of a new episode (one that records nothing if the database failed).

        ``live``: events and frames are committed by time as they come (see the module
        docstring); else (a finished trial being saved) in batches until :meth:`finish`.
        """
        if self.engine is None or user_id is None:
            return EpisodeRecording(self, None, None)

        def begin() -> int:
            with self.session() as s:
                row = ep_store.start_episode(
                    s, user_id, task, policy, seed, simulated=simulated, info=info, source=source
                )
                return row_id(row)

        eid = self.guard("cannot start an episode record", begin)
        return EpisodeRecording(self, eid, user_id if eid is not None else None, event_batch, live)

    def save(self, user_id: int, result: Any, policy: str, task: str, learn: bool) -> int | None:
        """A finished trial (its events, frames and, when ``learn``, constraint changes) as one episode.

        ``result`` is an ``app.experiments.trial.TrialResult`` (not imported: that package imports this one).
        """
        rec = self.start(
            user_id,
            task,
            policy,
            result.seed,
            {"case": result.case, "profile": result.user},
            event_batch=10_000,
            live=False,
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
        self,
        recorder: Recorder,
        episode_id: int | None,
        user_id: int | None,
        event_batch: int = EVENT_BATCH,
        live: bool = True,
    ) -> None:
        self.recorder, self.episode_id, self.user_id = recorder, episode_id, user_id
        self.finished = False
        self._log: ep_store.EventLog | None = None
        self._frames: FrameRecorder | None = None
        if episode_id is not None:
            on_error = None if recorder.strict else (lambda e: recorder._fail("cannot write the episode", e))
            self._log = ep_store.EventLog(
                recorder.session,
                episode_id,
                event_batch,
                on_error=on_error,
                max_age_s=EVENT_MAX_AGE_S if live else None,
            )
            self._frames = FrameRecorder(
                recorder.session, episode_id, on_error=on_error, max_age_s=FRAME_MAX_AGE_S if live else None
            )

    @property
    def sinks(self) -> tuple[Callable[[EpisodeEvent], None], ...]:
        return () if self._log is None else (self.event,)

    @property
    def frame_sinks(self) -> tuple[Callable[[SkeletonFrame], None], ...]:
        return () if self._frames is None else (self.frame,)

    def event(self, event: EpisodeEvent) -> None:
        if self._log is not None:
            self.recorder.guard("cannot write an event", self._log, event)

    def event_payload(self, kind: str, t: float, payload: dict[str, Any]) -> None:
        if self._log is not None:
            self.recorder.guard("cannot write an event", self._log.append, kind, t, payload)

    def frame(self, frame: SkeletonFrame) -> None:
        if self._frames is not None and self._log is not None:  # both, or neither (no record)
            self.recorder.guard("cannot write a frame", self._frames.add, frame)
            # the frames' steady beat also commits events that wait (none may follow for a while)
            self.recorder.guard("cannot write an event", self._log.flush_due)

    def finish(
        self,
        outcome: str,
        n_requests: int,
        duration_s: float,
        changes: Iterable[ConstraintChange] = (),
        on_conflict: repo.OnConflict = "keep_theirs",
    ) -> ConstraintModel | None:
        """Flush, store the constraint changes, then the outcome; the model as stored (None on failure).

        The episode is marked finished last, and only when every event and frame is in
        the database: a record marked finished is complete. If some could not be written,
        it stays unfinished (the warning says so) and is marked interrupted later.
        """
        if self.finished or self.episode_id is None:
            self.finished = True
            return None
        self.finished = True
        eid, uid, changes = self.episode_id, self.user_id, list(changes)
        log, frames = self._log, self._frames
        assert log is not None and frames is not None and uid is not None  # a record has all three
        self.recorder.guard("cannot write the events", log.flush)
        self.recorder.guard("cannot write the frames", frames.flush)
        if log.pending or frames.pending:
            why = f"{log.pending} events and {frames.pending} frames could not be written"
            self.recorder._fail("cannot close the episode record", StorageError(why))
            return None
        recorded = {"events": log.written, "frames": frames.frames_written}
        if log.dropped or frames.dropped:
            recorded["dropped"] = log.dropped + frames.dropped

        def close() -> ConstraintModel:
            with self.recorder.session() as s:
                if changes:
                    repo.save_constraint_changes(s, uid, changes, episode_id=eid, on_conflict=on_conflict)
                ep_store.finish_episode(s, eid, outcome, n_requests, duration_s, recorded)
                return repo.load_constraint_model(s, uid)

        return self.recorder.guard("cannot close the episode record", close)
