"""Logins: sessions, idle expiry, lock-out after five wrong passwords, every event audited."""

from datetime import UTC, datetime, timedelta

import pytest
from sqlmodel import Session

from app.auth.binding import check_binding, is_loopback
from app.auth.policy import Principal
from app.auth.service import AuthService, AuthSettings
from app.errors import BindingRefusedError, InvalidInputError, LoginError, PermissionDeniedError
from app.storage import audit, memory_engine
from app.storage.accounts import create_account, disable_account, set_password


class FakeNow:
    def __init__(self):
        self.t = datetime(2026, 12, 16, 9, 0, tzinfo=UTC)

    def __call__(self):
        return self.t

    def advance(self, s):
        self.t += timedelta(seconds=s)


@pytest.fixture
def setup():
    engine = memory_engine()
    with Session(engine) as s:
        create_account(s, "dr_lee", "good-password", "therapist")
        create_account(s, "op", "operator-pass", "operator")
    now = FakeNow()
    return engine, AuthService(engine, now=now), now


def actions(engine, who=None):
    with Session(engine) as s:
        return [(e.action, e.client) for e in audit.events(s, who=who)]


def test_login_logout_and_audit_with_client_address(setup):
    engine, auth, _ = setup
    sess = auth.login("dr_lee", "good-password", "10.0.0.5:4711")
    assert sess.role == "therapist" and auth.check(sess.token).username == "dr_lee"
    assert sess.principal == Principal("dr_lee", "therapist", "10.0.0.5:4711")
    auth.logout(sess.token)
    assert auth.check(sess.token) is None
    assert actions(engine, "dr_lee") == [("login", "10.0.0.5:4711"), ("logout", "10.0.0.5:4711")]
    with Session(engine) as s:
        ev = audit.events(s, who="dr_lee")[0]
    assert ev.when is not None and ev.target == "account:dr_lee"


def test_wrong_password_unknown_and_disabled_accounts_are_refused_alike(setup):
    engine, auth, _ = setup
    with pytest.raises(LoginError, match="wrong username or password"):
        auth.login("dr_lee", "bad-password", "c1")
    with pytest.raises(LoginError, match="wrong username or password"):
        auth.login("nobody", "good-password", "c1")
    with Session(engine) as s:
        disable_account(s, "op")
    with pytest.raises(LoginError, match="wrong username or password"):
        auth.login("op", "operator-pass", "c1")
    assert [a for a, _ in actions(engine)] == ["login_failed"] * 3


def test_five_wrong_passwords_lock_the_account_for_60_s(setup):
    engine, auth, now = setup
    for i in range(4):
        with pytest.raises(LoginError, match=f"{4 - i} more wrong password"):
            auth.login("dr_lee", "bad-password", "c1")
    with pytest.raises(LoginError, match="locked for 60 s more after 5 wrong passwords"):
        auth.login("dr_lee", "bad-password", "c1")
    now.advance(30)
    with pytest.raises(LoginError, match="locked for 30 s more"):  # the right password too
        auth.login("dr_lee", "good-password", "c1")
    auth.login("op", "operator-pass", "c2")  # other accounts are not affected
    now.advance(31)
    assert auth.login("dr_lee", "good-password", "c1").username == "dr_lee"
    got = [a for a, _ in actions(engine, "dr_lee")]
    assert got == ["login_failed"] * 5 + ["locked_out", "login_failed", "login"]
    # the count starts again after a good login: four more failures do not lock
    for _ in range(4):
        with pytest.raises(LoginError, match="more wrong password"):
            auth.login("dr_lee", "bad-password", "c1")


def test_a_lock_out_is_shared_by_every_process_using_the_database(setup):
    engine, auth, now = setup
    for _ in range(5):
        with pytest.raises(LoginError):
            auth.login("dr_lee", "bad-password", "c1")
    other = AuthService(engine, now=now)  # another app process on the same database
    with pytest.raises(LoginError, match="locked"):
        other.login("dr_lee", "good-password", "c9")
    with Session(engine) as s:
        set_password(s, "dr_lee", "new-password")  # an admin's passwd lifts it
    assert other.login("dr_lee", "new-password", "c9")


def test_idle_sessions_expire_after_30_minutes_and_use_restarts_the_clock(setup):
    engine, auth, now = setup
    sess = auth.login("dr_lee", "good-password", "c1")
    now.advance(29 * 60)
    assert auth.check(sess.token) is not None  # used: idle time restarts
    now.advance(29 * 60)
    assert auth.check(sess.token) is not None
    now.advance(30 * 60 + 1)
    assert auth.check(sess.token) is None and auth.check(sess.token) is None
    assert [a for a, _ in actions(engine, "dr_lee")] == ["login", "expired"]
    assert auth.check(None) is None and auth.check("forged") is None


def test_refused_actions_are_raised_and_audited(setup):
    engine, auth, _ = setup
    op = auth.login("op", "operator-pass", "c2").principal
    with pytest.raises(PermissionDeniedError, match="may not change a user's limits"):
        auth.authorize(op, "edit_limits", "user:1")
    with pytest.raises(PermissionDeniedError, match="log in first"):
        auth.authorize(None, "edit_limits")
    assert auth.authorize(op, "run_episodes") == op
    with Session(engine) as s:
        refused = audit.events(s, actions=["refused"])
    assert [(e.who, e.client, e.target) for e in refused] == [
        ("op", "c2", "user:1"),
        ("(not logged in)", "", ""),
    ]


def test_open_without_accounts_on_loopback_only():
    engine = memory_engine()
    auth = AuthService(engine)
    assert not auth.login_required() and auth.open_principal("c").may("edit_limits")
    assert AuthService(engine, loopback=False).login_required()
    with Session(engine) as s:
        create_account(s, "op", "operator-pass", "operator")
    assert auth.login_required() and auth.open_principal("c") is None


def test_binding_beyond_loopback_needs_an_admin_account():
    engine = memory_engine()
    for host in ("127.0.0.1", "127.0.1.1", "::1", "localhost"):
        assert is_loopback(host)
        check_binding(host, engine)
    for host in ("0.0.0.0", "", "192.168.1.20", "robot.clinic"):
        assert not is_loopback(host)
        with pytest.raises(BindingRefusedError, match="python -m app accounts add NAME --role admin"):
            check_binding(host, engine)
    with Session(engine) as s:
        create_account(s, "dr_lee", "good-password", "therapist")
    with pytest.raises(BindingRefusedError, match="no admin account"):
        check_binding("0.0.0.0", engine)  # a therapist is not enough
    with Session(engine) as s:
        create_account(s, "root", "admin-password", "admin")
    check_binding("0.0.0.0", engine)
    with Session(engine) as s:
        disable_account(s, "root")
    with pytest.raises(BindingRefusedError):
        check_binding("0.0.0.0", engine)


def test_settings_are_checked():
    with pytest.raises(InvalidInputError, match="max_failures"):
        AuthSettings(max_failures=0)
