"""Store simulated episodes as a live one is stored: episode row, events, frames, constraints."""

from __future__ import annotations

from sqlalchemy.engine import Engine
from sqlmodel import Session

from app.experiments.trial import TrialResult
from app.learning.constraints import ConstraintModel
from app.simuser.profile import UserProfile
from app.storage import episodes as ep_store
from app.storage import repository as repo
from app.storage.frames import FrameRecorder


class EpisodeStore:
    """Writes trial results into one database (the parent process owns it)."""

    def __init__(self, engine: Engine):
        self.engine = engine

    def session(self) -> Session:
        return Session(self.engine)

    def user(self, name: str, profile: UserProfile) -> int:
        """The stored user for this profile (created if new); UserConflictError for another body."""
        with self.session() as s:
            notes = f"simulated user from profile {profile.name}"
            u = repo.user_for_body(s, name, profile.height_m, profile.seated, notes)
            return int(u.id)  # type: ignore[arg-type]

    def constraints(self, user_id: int) -> ConstraintModel:
        with self.session() as s:
            return repo.load_constraint_model(s, user_id)

    def save(self, user_id: int, r: TrialResult, policy: str, task: str, learn: bool) -> int:
        """One episode with its events and frames; the constraint changes too when ``learn``."""
        with self.session() as s:
            row = ep_store.start_episode(
                s, user_id, task, policy, r.seed, simulated=True, info={"case": r.case, "profile": r.user}
            )
            eid = int(row.id)  # type: ignore[arg-type]
            ep_store.append_events(
                s, eid, [(i, t, kind, payload) for i, (kind, t, payload) in enumerate(r.events)]
            )
            ep_store.finish_episode(s, eid, r.outcome, r.requests, r.duration_s)
            if learn and r.changes:
                repo.save_constraint_changes(s, user_id, r.changes, episode_id=eid)
        rec = FrameRecorder(self.session, eid)
        for f in r.frames:
            rec.add(f)
        rec.flush()
        return eid
