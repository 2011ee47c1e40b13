"""Best-effort storage of live episodes: the episode runs even when the database does not.

A live episode is stored as a batch episode is (``app.experiments.store``):
an episode row, its events (an :class:`~app.storage.episodes.EventLog` sink
that writes in batches), its skeleton frames (a
:class:`~app.storage.frames.FrameRecorder`), and at the end the outcome and
the learner's constraint changes. The user's constraints are read from the
database at the start, so learning carries over between episodes.

Nothing here raises: a database problem becomes :attr:`LiveStorage.warning`
(shown in the panel) and the episode goes on unrecorded.
"""

from __future__ import annotations

from collections.abc import Callable

from sqlalchemy.exc import SQLAlchemyError
from sqlmodel import Session

from app.errors import DressingError
from app.learning.constraints import ConstraintModel
from app.simuser.profile import UserProfile
from app.storage import episodes as ep_store
from app.storage import repository as repo
from app.storage import user_settings
from app.storage.db import create_engine_for, init_db, safe_url
from app.storage.frames import FrameRecorder

EVENT_BATCH = 20  # events per transaction (the finish event flushes at once)
STORAGE_ERRORS = (DressingError, SQLAlchemyError, OSError)


class LiveStorage:
    """One database for the live app's episodes; ``warning`` says what went wrong, if anything."""

    def __init__(self, url: str | None = None) -> None:
        self.warning = ""
        """The last storage problem, in words for the operator ("" when all is well)."""
        self.engine = None
        self.where = "db/dressing.sqlite" if url is None else safe_url(url)
        try:
            engine = create_engine_for(url)
            init_db(engine)
            self.engine = engine
        except STORAGE_ERRORS as e:
            self._warn("cannot open the database", e)

    @property
    def available(self) -> bool:
        return self.engine is not None

    def _warn(self, what: str, e: Exception) -> None:
        self.warning = f"Storage: {what} ({self.where}): {e}. Episodes are not being recorded."

    def session(self) -> Session:
        return Session(self.engine)

    def user(self, profile: UserProfile) -> tuple[int | None, ConstraintModel | None]:
        """The user's row id (created if new) and stored constraints; (None, None) on failure."""
        if self.engine is None:
            return None, None
        try:
            with self.session() as s:
                u = repo.find_user(s, profile.name) or repo.create_user(
                    s,
                    profile.name,
                    profile.height_m,
                    profile.seated,
                    notes=f"simulated user from profile {profile.name}",
                )
                uid = int(u.id)  # type: ignore[arg-type]
                return uid, repo.load_constraint_model(s, uid)
        except STORAGE_ERRORS as e:
            self._warn("cannot read the user", e)
            return None, None

    def stillness_tolerance(self, user_id: int | None) -> float | None:
        """The user's stored stillness tolerance [m] (None: the default, or the database failed)."""
        if self.engine is None or user_id is None:
            return None
        try:
            with self.session() as s:
                return user_settings.stillness_tolerance(s, user_id)
        except STORAGE_ERRORS as e:
            self._warn("cannot read the user's stillness tolerance", e)
            return None

    def start(self, user_id: int | None, task: str, policy: str, seed: int, profile: str) -> EpisodeRecording:
        """A recording of a new episode (one that records nothing if the database failed)."""
        if self.engine is None or user_id is None:
            return EpisodeRecording(self, None, None)
        try:
            with self.session() as s:
                row = ep_store.start_episode(
                    s, user_id, task, policy, seed, simulated=True, info={"profile": profile, "live": True}
                )
                return EpisodeRecording(self, int(row.id), user_id)  # type: ignore[arg-type]
        except STORAGE_ERRORS as e:
            self._warn("cannot start an episode record", e)
            return EpisodeRecording(self, None, None)


class EpisodeRecording:
    """Sinks for one episode's events and frames, and :meth:`finish` to close the record."""

    def __init__(self, storage: LiveStorage, episode_id: int | None, user_id: int | None) -> None:
        self.storage, self.episode_id, self.user_id = storage, episode_id, user_id
        self.finished = False
        self._log = self._frames = None
        if episode_id is not None:
            on_error = lambda e: storage._warn("cannot write the episode", e)  # noqa: E731
            self._log = ep_store.EventLog(storage.session, episode_id, EVENT_BATCH, on_error=on_error)
            self._frames = FrameRecorder(storage.session, episode_id, on_error=on_error)

    @property
    def sinks(self) -> tuple[Callable, ...]:
        return () if self._log is None else (self._event,)

    @property
    def frame_sinks(self) -> tuple[Callable, ...]:
        return () if self._frames is None else (self._frame,)

    def _event(self, event) -> None:
        self._guard("cannot write an event", self._log, event)  # type: ignore[arg-type]

    def _frame(self, frame) -> None:
        self._guard("cannot write a frame", self._frames.add, frame)  # type: ignore[union-attr]

    def _guard(self, what: str, fn: Callable, *args) -> bool:
        try:
            fn(*args)
            return True
        except STORAGE_ERRORS as e:
            self.storage._warn(what, e)
            return False

    def finish(self, outcome: str, n_requests: int, duration_s: float, changes) -> ConstraintModel | None:
        """Flush, store the outcome and the constraint changes; the model as stored (None on failure)."""
        if self.finished or self.episode_id is None:
            self.finished = True
            return None
        self.finished = True
        eid, uid = self.episode_id, self.user_id
        self._guard("cannot write the events", self._log.flush)  # type: ignore[union-attr]
        self._guard("cannot write the frames", self._frames.flush)  # type: ignore[union-attr]
        model: list[ConstraintModel] = []

        def close() -> None:
            with self.storage.session() as s:
                ep_store.finish_episode(s, eid, outcome, n_requests, duration_s)
                if changes:
                    repo.save_constraint_changes(s, uid, changes, episode_id=eid, on_conflict="keep_theirs")
                model.append(repo.load_constraint_model(s, uid))

        self._guard("cannot close the episode record", close)
        return model[0] if model else None
