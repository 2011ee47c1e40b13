"""Logins for the web app: sessions with idle expiry, lock-out after failed logins, all audited.

:class:`AuthService` checks passwords against the accounts table, keeps the
sessions of logged-in clients (a random token each, in memory: a restart logs
everyone out), ends a session idle longer than ``idle_timeout_s`` and locks an
account for ``lockout_s`` after ``max_failures`` wrong passwords in a row (in
the database, so every process sharing it sees the lock). Every login,
failure, lock-out, logout, expiry and refused action is an
:class:`~app.storage.models.AuditEvent` with the time and the client's address.

``login_required``: with no account in the database and a loopback bind, the
app runs open (:data:`~app.auth.policy.OPEN`); once an account exists, every
client logs in.
"""

from __future__ import annotations

import secrets
import threading
from collections.abc import Callable
from dataclasses import dataclass, replace
from datetime import UTC, datetime, timedelta
from typing import NoReturn

from sqlalchemy import Engine, update
from sqlmodel import Session, col

from app.auth.policy import OPEN, POLICY, Principal, require
from app.errors import InvalidInputError, LoginError, PermissionDeniedError
from app.storage import audit
from app.storage.accounts import authenticate, count_accounts, find_account
from app.storage.models import Account, utcnow

LOCAL = "local"
"""Who the open app's actions are audited as."""


@dataclass(frozen=True)
class AuthSettings:
    idle_timeout_s: float = 30 * 60.0  # [s] a session unused this long ends
    max_failures: int = 5  # wrong passwords in a row that lock an account
    lockout_s: float = 60.0  # [s] how long it stays locked

    def __post_init__(self) -> None:
        if not (self.idle_timeout_s > 0 and self.lockout_s > 0 and self.max_failures >= 1):
            raise InvalidInputError(
                f"auth settings: idle_timeout_s and lockout_s must be > 0 and max_failures >= 1; got {self!r}"
            )


@dataclass(frozen=True)
class AuthSession:
    """One logged-in client."""

    token: str
    username: str
    role: str
    client: str
    started: datetime
    last_seen: datetime

    @property
    def principal(self) -> Principal:
        return Principal(self.username, self.role, self.client)


def aware(t: datetime) -> datetime:
    """SQLite hands back naive datetimes: they are UTC."""
    return t if t.tzinfo is not None else t.replace(tzinfo=UTC)


class AuthService:
    """Logins, sessions and permission checks for one app process (thread-safe)."""

    def __init__(
        self,
        engine: Engine,
        settings: AuthSettings = AuthSettings(),
        loopback: bool = True,
        now: Callable[[], datetime] = utcnow,
    ) -> None:
        self.engine, self.settings, self.loopback, self.now = engine, settings, loopback, now
        self._sessions: dict[str, AuthSession] = {}
        self._ended: dict[str, str] = {}  # token -> why its session ended (for the browser's note)
        self._lock = threading.Lock()

    # ----------------------------------------------------------------- open or not
    def login_required(self) -> bool:
        """True once any account exists (or off loopback); asked afresh each time."""
        if not self.loopback:
            return True
        with Session(self.engine) as s:
            return count_accounts(s, active_only=False) > 0

    def open_principal(self, client: str) -> Principal | None:
        """The open app's principal, or None when clients must log in."""
        return None if self.login_required() else Principal(LOCAL, OPEN, client)

    # ----------------------------------------------------------------------- login
    def login(self, username: str, password: str, client: str) -> AuthSession:
        """A new session, or LoginError saying why not (wrong password, locked for N s)."""
        username = username.strip()
        now = self.now()
        with Session(self.engine) as s:
            account = find_account(s, username)
            if account is not None and account.locked_until is not None:
                left = (aware(account.locked_until) - now).total_seconds()
                if left > 0:
                    audit.record(s, "login_failed", username, client, f"account:{username}", "locked out")
                    raise LoginError(self._locked_message(username, left))
            ok = authenticate(s, username, password)
            if ok is None:
                self._failed(s, username, account, client, now)
            s.exec(
                update(Account)
                .where(col(Account.id) == ok.id)
                .values(failed_logins=0, locked_until=None, last_login=now)
            )
            s.commit()
            audit.record(s, "login", username, client, f"account:{username}", ok.role)
            role = ok.role
        session = AuthSession(secrets.token_urlsafe(24), username, role, client, now, now)
        with self._lock:
            self._sessions[session.token] = session
        return session

    def _failed(
        self, s: Session, username: str, account: Account | None, client: str, now: datetime
    ) -> NoReturn:
        """Count a wrong password (atomically, in SQL) and lock the account at the limit; raises."""
        n_max = self.settings.max_failures
        if account is None or not account.active:
            audit.record(s, "login_failed", username, client, f"account:{username}", "unknown or disabled")
            raise LoginError("wrong username or password")
        s.exec(
            update(Account)
            .where(col(Account.id) == account.id)
            .values(failed_logins=Account.failed_logins + 1)
        )
        s.commit()
        s.refresh(account)  # the count as the UPDATE left it (other logins may have counted too)
        n = account.failed_logins
        audit.record(
            s, "login_failed", username, client, f"account:{username}", f"wrong password ({n} of {n_max})"
        )
        if n < n_max:
            left = n_max - n
            raise LoginError(
                f"wrong username or password ({left} more wrong password{'s' if left > 1 else ''} "
                f"lock the account for {self.settings.lockout_s:.0f} s)"
            )
        until = now + timedelta(seconds=self.settings.lockout_s)
        s.exec(
            update(Account).where(col(Account.id) == account.id).values(failed_logins=0, locked_until=until)
        )
        s.commit()
        audit.record(
            s,
            "locked_out",
            username,
            client,
            f"account:{username}",
            f"{n} wrong passwords: locked until {until:%H:%M:%S} UTC",
        )
        raise LoginError(self._locked_message(username, self.settings.lockout_s))

    def _locked_message(self, username: str, left_s: float) -> str:
        return (
            f"account {username!r} is locked for {max(1, round(left_s))} s more after "
            f"{self.settings.max_failures} wrong passwords; try again then"
        )

    # -------------------------------------------------------------------- sessions
    def check(self, token: str | None, touch: bool = True) -> AuthSession | None:
        """The session of ``token`` if still valid, else None; ``touch`` (a use of the session)
        restarts its idle time."""
        if not token:
            return None
        now = self.now()
        with self._lock:
            session = self._sessions.get(token)
            if session is None:
                return None
            if (now - session.last_seen).total_seconds() > self.settings.idle_timeout_s:
                del self._sessions[token]
                minutes = self.settings.idle_timeout_s / 60
                self._ended[token] = f"Your session ended after {minutes:.0f} min without use: log in again."
                expired = session
            else:
                if touch:
                    self._sessions[token] = session = replace(session, last_seen=now)
                return session
        with Session(self.engine) as s:
            idle = self.settings.idle_timeout_s / 60
            audit.record(
                s,
                "expired",
                expired.username,
                expired.client,
                f"account:{expired.username}",
                f"idle > {idle:.0f} min",
            )
        return None

    def logout(self, token: str, why: str = "") -> None:
        with self._lock:
            session = self._sessions.pop(token, None)
        if session is not None:
            with Session(self.engine) as s:
                audit.record(
                    s, "logout", session.username, session.client, f"account:{session.username}", why
                )

    def end_sessions_of(self, username: str, why: str) -> int:
        """Log out every session of ``username`` (its account was disabled); how many ended."""
        with self._lock:
            tokens = [t for t, x in self._sessions.items() if x.username == username]
            for t in tokens:
                self._ended[t] = f"Logged out: {why}."
        for t in tokens:
            self.logout(t, why)
        return len(tokens)

    def ended_why(self, token: str) -> str:
        """Why the session of ``token`` ended ("" if it did not, or nobody said)."""
        with self._lock:
            return self._ended.get(token, "")

    def sessions(self) -> list[AuthSession]:
        with self._lock:
            return list(self._sessions.values())

    # ------------------------------------------------------------------ permission
    def authorize(self, principal: Principal | None, action: str, target: str = "") -> Principal:
        """``principal`` if it may do ``action``; else the refusal is audited and raised."""
        if principal is None:
            what = POLICY[action][0] if action in POLICY else action
            with Session(self.engine) as s:
                audit.record(s, "refused", "(not logged in)", "", target, f"may not {what}: not logged in")
            raise PermissionDeniedError(f"log in first to {what}")
        try:
            require(principal, action)
        except PermissionDeniedError as e:
            with Session(self.engine) as s:
                audit.record(s, "refused", principal.username, principal.client, target, str(e))
            raise
        return principal
