"""Accounts of the people who log in (operator, therapist, admin), with scrypt password hashes.

Hash format: ``scrypt$<n>$<r>$<p>$<salt hex>$<hash hex>`` (hashlib.scrypt,
16-byte random salt, 32-byte key), compared in constant time.
"""

from __future__ import annotations

import hashlib
import hmac
import secrets

from sqlalchemy import func
from sqlmodel import Session, col, select

from app.errors import InvalidInputError, UnknownNameError
from app.storage.models import Account
from app.storage.repository import commit_unique, find_named, get_named, storage_op

ROLES: tuple[str, ...] = ("operator", "therapist", "admin")
SCRYPT_N, SCRYPT_R, SCRYPT_P = 2**14, 8, 1  # ~16 MB and tens of ms per hash
MIN_PASSWORD = 8


def hash_password(password: str, *, n: int = SCRYPT_N, r: int = SCRYPT_R, p: int = SCRYPT_P) -> str:
    if len(password) < MIN_PASSWORD:
        raise InvalidInputError(f"a password needs at least {MIN_PASSWORD} characters")
    salt = secrets.token_bytes(16)
    key = hashlib.scrypt(password.encode(), salt=salt, n=n, r=r, p=p, dklen=32)
    return f"scrypt${n}${r}${p}${salt.hex()}${key.hex()}"


def verify_password(password: str, stored: str) -> bool:
    """True if ``password`` matches the stored hash (False for any malformed hash)."""
    try:
        scheme, n, r, p, salt, key = stored.split("$")
        if scheme != "scrypt":
            return False
        got = hashlib.scrypt(
            password.encode(), salt=bytes.fromhex(salt), n=int(n), r=int(r), p=int(p), dklen=len(key) // 2
        )
    except (ValueError, TypeError):
        return False
    return hmac.compare_digest(got.hex(), key)


@storage_op("creating an account")
def create_account(session: Session, username: str, password: str, role: str = "operator") -> Account:
    if role not in ROLES:
        raise UnknownNameError("role", role, ROLES)
    if not username or not username.strip():
        raise InvalidInputError("an account needs a non-empty username")
    account = Account(username=username, password_hash=hash_password(password), role=role)
    session.add(account)
    return commit_unique(session, account, f"an account named {username!r} already exists")


@storage_op("logging in")
def authenticate(session: Session, username: str, password: str) -> Account | None:
    """The active account if the password matches, else None (same answer for unknown names)."""
    account = find_named(session, Account, Account.username, username)
    if account is None or not account.active:
        verify_password(password, _DUMMY)  # same work either way: no timing hint of which names exist
        return None
    return account if verify_password(password, account.password_hash) else None


@storage_op("changing a password")
def set_password(session: Session, username: str, password: str) -> None:
    account = get_account(session, username)
    account.password_hash = hash_password(password)
    account.failed_logins, account.locked_until = 0, None
    session.add(account)
    session.commit()


@storage_op("reading accounts")
def find_account(session: Session, username: str) -> Account | None:
    return find_named(session, Account, Account.username, username, fresh=True)


@storage_op("reading accounts")
def get_account(session: Session, username: str) -> Account:
    """The account by username; UnknownNameError lists the existing ones."""
    return get_named(session, Account, Account.username, username, "account", fresh=True)


@storage_op("reading accounts")
def list_accounts(session: Session) -> list[Account]:
    return list(session.exec(select(Account).order_by(Account.username)))


@storage_op("disabling an account")
def disable_account(session: Session, username: str) -> Account:
    """Nobody can log in with it any more; the account and what it did stay on record."""
    account = get_account(session, username)
    account.active = False
    session.add(account)
    session.commit()
    session.refresh(account)
    return account


@storage_op("reading accounts")
def count_accounts(session: Session, role: str | None = None, active_only: bool = True) -> int:
    q = select(func.count()).select_from(Account)
    if role is not None:
        q = q.where(Account.role == role)
    if active_only:
        q = q.where(col(Account.active).is_(True))
    return int(session.exec(q).one())


_DUMMY = hash_password("not-a-real-password")
