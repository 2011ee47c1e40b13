"""Managing accounts: add, reset a password, disable, with one set of rules and one audit.

Both ``python -m app accounts`` and the admin's Accounts page in the browser call these, so a
rule (a known role, a unique name, a long enough password) and the audit row (``who`` and the
``client``: ``cli`` or the browser's address) are the same whichever way an account changes.
"""

from __future__ import annotations

from dataclasses import dataclass
from datetime import datetime

from sqlalchemy import Engine
from sqlmodel import Session

from app.errors import InvalidInputError, UnknownNameError
from app.storage import accounts as acc
from app.storage import audit
from app.storage.models import Account


@dataclass(frozen=True)
class AccountRow:
    """An account as the list shows it (never its password hash)."""

    username: str
    role: str
    active: bool
    created: datetime
    last_login: datetime | None
    locked_until: datetime | None = None


def check_new(session: Session, username: str, role: str) -> None:
    """The rules of a new account that need no password (asked before one is typed)."""
    if role not in acc.ROLES:
        raise UnknownNameError("role", role, acc.ROLES)
    if not username.strip():
        raise InvalidInputError("an account needs a non-empty username")
    if acc.find_account(session, username.strip()) is not None:
        raise InvalidInputError(
            f"an account named {username.strip()!r} already exists (give it a new password instead)"
        )


def add_account(engine: Engine, username: str, role: str, password: str, who: str, client: str) -> AccountRow:
    with Session(engine) as s:
        check_new(s, username, role)
        a = acc.create_account(s, username.strip(), password, role)
        audit.record(s, "account_add", who, client, f"account:{a.username}", a.role)
        return _row(a)


def reset_password(engine: Engine, username: str, password: str, who: str, client: str) -> None:
    """A new password (also lifts a lock-out)."""
    with Session(engine) as s:
        acc.set_password(s, username, password)
        audit.record(s, "account_passwd", who, client, f"account:{username}")


def disable(engine: Engine, username: str, who: str, client: str) -> None:
    """Nobody can log in with it any more; it stays on record with what it did."""
    with Session(engine) as s:
        acc.disable_account(s, username)
        audit.record(s, "account_disable", who, client, f"account:{username}")


def list_rows(engine: Engine) -> list[AccountRow]:
    with Session(engine) as s:
        return [_row(a) for a in acc.list_accounts(s)]


def _row(a: Account) -> AccountRow:
    return AccountRow(a.username, a.role, bool(a.active), a.created, a.last_login, a.locked_until)
