"""The audit of everything that is not a constraint edit: logins, failed logins, lock-outs,
logouts, expired sessions, refused actions, account and user-record changes.

One :class:`~app.storage.models.AuditEvent` row each, with the time, who, the
client's address and what happened. Constraint edits have their own audit
(``constraint_edits``, :mod:`app.storage.repository`).
"""

from __future__ import annotations

from collections.abc import Iterable
from typing import Any

from sqlmodel import Session, col, select

from app.storage.models import AuditEvent
from app.storage.repository import storage_op

ACTIONS: tuple[str, ...] = (
    "login",
    "login_failed",
    "locked_out",
    "logout",
    "expired",
    "refused",
    "account_add",
    "account_passwd",
    "account_disable",
    "user_edit",
    "user_add",
)


@storage_op("writing the audit")
def record(
    session: Session,
    action: str,
    who: str,
    client: str = "",
    target: str = "",
    detail: str = "",
    before: dict[str, Any] | None = None,
    after: dict[str, Any] | None = None,
) -> AuditEvent:
    """Store one audit event and commit it."""
    assert action in ACTIONS, action
    ev = AuditEvent(
        who=who, client=client, action=action, target=target, detail=detail, before=before, after=after
    )
    session.add(ev)
    session.commit()
    session.refresh(ev)
    return ev


@storage_op("reading the audit")
def events(
    session: Session,
    actions: Iterable[str] | None = None,
    target: str | None = None,
    who: str | None = None,
) -> list[AuditEvent]:
    """Audit events, oldest first, optionally of some actions, one target or one person."""
    q = select(AuditEvent).order_by(col(AuditEvent.id))
    if actions is not None:
        q = q.where(col(AuditEvent.action).in_(list(actions)))
    if target is not None:
        q = q.where(AuditEvent.target == target)
    if who is not None:
        q = q.where(AuditEvent.who == who)
    return list(session.exec(q))
