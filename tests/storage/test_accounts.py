"""Accounts: scrypt password hashes, roles, login."""

import pytest
from sqlmodel import Session

from app.errors import InvalidInputError, UnknownNameError
from app.storage import memory_engine
from app.storage.accounts import authenticate, create_account, hash_password, set_password, verify_password


def test_hash_is_salted_scrypt_and_verifies():
    a, b = hash_password("correct horse"), hash_password("correct horse")
    assert a.startswith("scrypt$") and a != b  # salted
    assert verify_password("correct horse", a) and not verify_password("wrong horse", a)
    assert not verify_password("correct horse", "md5$abc") and not verify_password("x", "garbage")


def test_login_with_roles_and_password_change():
    with Session(memory_engine()) as s:
        acc = create_account(s, "dr_lee", "s3cret-pass", role="therapist")
        assert acc.role == "therapist" and "s3cret" not in acc.password_hash
        assert authenticate(s, "dr_lee", "s3cret-pass").id == acc.id
        assert authenticate(s, "dr_lee", "nope-nope") is None
        assert authenticate(s, "nobody", "s3cret-pass") is None
        set_password(s, "dr_lee", "another-pass")
        assert authenticate(s, "dr_lee", "another-pass") is not None
        with pytest.raises(InvalidInputError, match="already exists"):
            create_account(s, "dr_lee", "whatever-pass")
        with pytest.raises(UnknownNameError, match="therapist"):
            create_account(s, "eve", "whatever-pass", role="root")
        with pytest.raises(InvalidInputError, match="at least 8"):
            create_account(s, "eve", "short")
