"""Store simulated episodes as a live one is stored: episode row, events, frames, constraints."""

from __future__ import annotations

from sqlalchemy.engine import Engine
from sqlmodel import Session

from app.experiments.trial import TrialResult
from app.learning.constraints import ConstraintChange, ConstraintModel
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
        with self.session() as s:
            u = repo.find_user(s, name) or repo.create_user(
                s, name, profile.height_m, profile.seated, notes=f"simulated user from profile {profile.name}"
            )
            return int(u.id)  # type: ignore[arg-type]

    def constraints(self, user_id: int) -> ConstraintModel:
        with self.session() as s:
            return repo.load_constraint_model(s, user_id)

    def teach(self, user_id: int, model: ConstraintModel) -> ConstraintModel:
        """Store ``model``'s constraints for the user (those on a part, axis and side it has not got)."""
        have = self.constraints(user_id)
        new = [c for c in model if not have.find(c.part, c.axis, c.op)]
        changes = [
            ConstraintChange("inferred", None, c, "taught before the trials (section 4.2)") for c in new
        ]
        with self.session() as s:
            return repo.save_constraint_changes(s, user_id, changes, who="simulation: taught (section 4.2)")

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
