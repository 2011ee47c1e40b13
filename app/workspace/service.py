"""What a therapist (or anyone) does in the workspace, permission-checked and audited.

Every method takes the :class:`~app.auth.policy.Principal` asking (None when nobody is
logged in: a browser whose session ended); one that may not do it gets PermissionDeniedError,
and the refusal is audited (:meth:`AuthService.authorize`). Every change needs a reason, stored with it
(who, when, before -> after, why). Constraint changes carry the version the
person saw: a stale one is refused with the current value
(:class:`~app.storage.repository.ConstraintConflictError` ``.current``), so
nothing is silently overwritten. Users are deactivated, never deleted.
"""

from __future__ import annotations

from dataclasses import dataclass
from datetime import datetime
from typing import Any

from sqlalchemy import Engine
from sqlmodel import Session, col, select

from app.auth.policy import Principal
from app.auth.service import AuthService, aware
from app.errors import InvalidInputError
from app.learning.constraints import Constraint
from app.storage import audit, user_settings
from app.storage import repository as repo
from app.storage.models import ConstraintEdit, User, row_id
from app.workspace import history as hist
from app.workspace.limits import PlainLimit, from_display, plain, to_display, unit_of


@dataclass(frozen=True)
class UserView:
    id: int
    name: str
    height_m: float | None
    seated: bool
    notes: str
    active: bool

    @staticmethod
    def of(u: User) -> UserView:
        return UserView(row_id(u), u.name, u.height_m, u.seated, u.notes, u.active)


@dataclass(frozen=True)
class ConstraintView:
    """One row of the therapist's table."""

    constraint: Constraint
    confidence: float
    value: float
    """The bound in the display unit."""
    unit: str
    """cm or deg."""
    plain: str
    """In words: "head cannot come closer to Baxter than 90 cm"."""
    last_change: datetime | None
    last_who: str


def _reason(why: str) -> str:
    why = (why or "").strip()
    if not why:
        raise InvalidInputError("every change needs a reason: say why in a few words")
    return why


class Workspace:
    def __init__(self, engine: Engine, auth: AuthService, initial_confidence: float = 1.0) -> None:
        self.engine, self.auth, self.initial_confidence = engine, auth, initial_confidence

    def _session(self) -> Session:
        return Session(self.engine, expire_on_commit=False)

    # ------------------------------------------------------------------- reading
    def users(self, p: Principal | None, include_inactive: bool = True) -> list[UserView]:
        self.auth.authorize(p, "view_limits")
        with self._session() as s:
            return [UserView.of(u) for u in repo.list_users(s, include_inactive)]

    def user(self, p: Principal | None, user: int | str) -> UserView:
        self.auth.authorize(p, "view_limits")
        with self._session() as s:
            return UserView.of(repo.get_user(s, user))

    def constraints(self, p: Principal | None, user: int | str) -> list[ConstraintView]:
        self.auth.authorize(p, "view_limits", f"user:{user}")
        with self._session() as s:
            model = repo.load_constraint_model(s, user)
            last = self._last_changes(s, [c.id for c in model if c.id is not None])
        views = []
        for c in model:
            when, who = last.get(c.id, (None, "")) if c.id is not None else (None, "")
            views.append(
                ConstraintView(
                    c,
                    c.confidence(self.initial_confidence),
                    to_display(c.axis, c.bound),
                    unit_of(c.axis),
                    plain(c),
                    when,
                    who,
                )  # fmt: skip
            )
        return views

    @staticmethod
    def _last_changes(s: Session, ids: list[int]) -> dict[int, tuple[datetime, str]]:
        if not ids:
            return {}
        q = (
            select(ConstraintEdit)
            .where(col(ConstraintEdit.constraint_id).in_(ids))
            .order_by(col(ConstraintEdit.id))
        )
        return {e.constraint_id: (aware(e.when), e.who) for e in s.exec(q)}

    def history(
        self, p: Principal | None, user: int | str, people_only: bool = False
    ) -> list[hist.HistoryRow]:
        self.auth.authorize(p, "view_history", f"user:{user}")
        with self._session() as s:
            return hist.user_history(s, user, people_only)

    def history_csv(self, p: Principal | None, user: int | str) -> str:
        self.auth.authorize(p, "export_history", f"user:{user}")
        with self._session() as s:
            return hist.history_csv(hist.user_history(s, user))

    def plots(self, p: Principal | None, user: int | str) -> tuple[list[hist.Series], hist.Series]:
        """(confidence of each constraint over the episodes, requests per episode)."""
        self.auth.authorize(p, "view_history", f"user:{user}")
        with self._session() as s:
            return hist.confidence_series(s, user, self.initial_confidence), hist.requests_series(s, user)

    # --------------------------------------------------------------- constraints
    def set_bound(self, p: Principal | None, uid: str, version: int, value: float, why: str) -> Constraint:
        """A new bound in the display unit (cm or deg); the constraint becomes a therapist's."""
        p = self.auth.authorize(p, "edit_limits", f"constraint:{uid}")
        why = _reason(why)
        with self._session() as s:
            axis = repo.get_constraint(s, uid).axis
            return repo.edit_constraint(
                s, uid, version, p.username, why, bound=from_display(axis, value), source="therapist"
            )

    def set_locked(self, p: Principal | None, uid: str, version: int, locked: bool, why: str) -> Constraint:
        p = self.auth.authorize(p, "edit_limits", f"constraint:{uid}")
        why = _reason(why)
        with self._session() as s:
            return repo.edit_constraint(s, uid, version, p.username, why, locked=locked)

    def set_confidence(
        self, p: Principal | None, uid: str, version: int, conf0: float | None, why: str
    ) -> Constraint:
        p = self.auth.authorize(p, "edit_limits", f"constraint:{uid}")
        why = _reason(why)
        with self._session() as s:
            return repo.edit_constraint(s, uid, version, p.username, why, conf0=conf0)

    def add_limit(
        self,
        p: Principal | None,
        user: int | str,
        limit: PlainLimit,
        why: str,
        conf0: float | None = None,
        locked: bool = False,
    ) -> Constraint:
        """A therapist's limit in plain terms, starting at the confidence ``conf0`` they give."""
        p = self.auth.authorize(p, "edit_limits", f"user:{user}")
        why = _reason(why)
        c = limit.constraint(conf0=conf0, locked=locked)
        with self._session() as s:
            return repo.add_constraint(s, user, c, p.username, why)

    def delete(self, p: Principal | None, uid: str, version: int, why: str) -> None:
        p = self.auth.authorize(p, "edit_limits", f"constraint:{uid}")
        why = _reason(why)
        with self._session() as s:
            repo.delete_constraint(s, uid, version, p.username, why)

    # --------------------------------------------------------------------- users
    def add_user(
        self, p: Principal | None, name: str, height_m: float | None, seated: bool, notes: str, why: str
    ) -> UserView:
        p = self.auth.authorize(p, "edit_users")
        why = _reason(why)
        with self._session() as s:
            u = repo.create_user(s, name, height_m, seated, notes)
            after = {"name": u.name, "height_m": u.height_m, "seated": u.seated, "notes": u.notes}
            audit.record(s, "user_add", p.username, p.client, f"user:{u.id}", why, None, after)
            return UserView.of(u)

    def edit_user(self, p: Principal | None, user: int | str, why: str, **fields: Any) -> UserView:
        p = self.auth.authorize(p, "edit_users", f"user:{user}")
        why = _reason(why)
        with self._session() as s:
            return UserView.of(repo.edit_user(s, user, p.username, why, p.client, **fields))

    # ------------------------------------------------------------ user settings
    def stillness_tolerance_mm(self, p: Principal | None, user: int | str) -> float | None:
        """The user's stillness tolerance [mm] (app.storage.user_settings), None for the default."""
        self.auth.authorize(p, "view_limits", f"user:{user}")
        with self._session() as s:
            value = user_settings.stillness_tolerance(s, user)
        return None if value is None else round(value * 1000, 1)

    def set_stillness_tolerance_mm(
        self, p: Principal | None, user: int | str, value_mm: float | None, why: str
    ) -> float | None:
        """Set (None: back to the default) how far [mm] the person may move beyond the tracker's
        noise and count as still before the arm starts: a limit of the person, audited like one."""
        p = self.auth.authorize(p, "edit_limits", f"user:{user}")
        why = _reason(why)
        value_m = None if value_mm is None else float(value_mm) / 1000
        with self._session() as s:
            u = user_settings.set_stillness_tolerance(s, user, value_m, p.username, why)
            value = u.stillness_tolerance_m
        return None if value is None else round(value * 1000, 1)

    def deactivate_user(self, p: Principal | None, user: int | str, why: str) -> UserView:
        """The user is kept with their history; the operator console no longer offers them."""
        return self.edit_user(p, user, why, active=False)
