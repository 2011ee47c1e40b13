"""``python -m app accounts ...`` and ``run --host`` through the real command line."""

from __future__ import annotations

import json
import socket
import subprocess
import sys
import time
from pathlib import Path

import pytest
from sqlmodel import Session

from app.auth.service import AuthService
from app.errors import LoginError
from app.storage import audit, create_engine_for

ROOT = Path(__file__).resolve().parents[2]


def app(*args: str, stdin: str = "", timeout: float = 120) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-m", "app", *args],
        cwd=ROOT,
        input=stdin,
        capture_output=True,
        text=True,
        timeout=timeout,
    )


@pytest.fixture
def db(tmp_path):
    return f"sqlite:///{tmp_path / 'clinic.sqlite'}"


def test_accounts_add_list_passwd_disable(db):
    r = app("accounts", "add", "dr_lee", "--role", "therapist", "--db", db, stdin="first-password\n")
    assert r.returncode == 0 and "created" in r.stdout, r.stderr
    assert app("accounts", "add", "ann", "--db", db, stdin="ann-password\n").returncode == 0
    listed = json.loads(app("accounts", "list", "--json", "--db", db).stdout)
    assert [(a["username"], a["role"], a["active"]) for a in listed] == [
        ("ann", "operator", True),
        ("dr_lee", "therapist", True),
    ]
    assert "dr_lee    therapist  yes" in app("accounts", "list", "--db", db).stdout
    engine = create_engine_for(db)
    auth = AuthService(engine)
    assert auth.login("dr_lee", "first-password", "t").role == "therapist"
    assert app("accounts", "passwd", "dr_lee", "--db", db, stdin="second-password\n").returncode == 0
    with pytest.raises(LoginError):
        auth.login("dr_lee", "first-password", "t")
    assert auth.login("dr_lee", "second-password", "t")
    r = app("accounts", "disable", "dr_lee", "--db", db)
    assert r.returncode == 0 and "disabled" in r.stdout
    with pytest.raises(LoginError):
        auth.login("dr_lee", "second-password", "t")
    assert json.loads(app("accounts", "list", "--json", "--db", db).stdout)[1]["active"] is False
    with Session(engine) as s:
        got = [
            (e.action, e.client, e.target)
            for e in audit.events(s, actions=["account_add", "account_passwd", "account_disable"])
        ]
    assert got == [
        ("account_add", "cli", "account:dr_lee"),
        ("account_add", "cli", "account:ann"),
        ("account_passwd", "cli", "account:dr_lee"),
        ("account_disable", "cli", "account:dr_lee"),
    ]


def test_account_errors_say_what_is_valid(db):
    r = app("accounts", "add", "eve", "--role", "root", "--db", db, stdin="long-enough-pw\n")
    assert r.returncode == 2 and "unknown role 'root' (valid: operator, therapist, admin)" in r.stderr
    r = app("accounts", "add", "eve", "--db", db, stdin="short\n")
    assert r.returncode == 2 and "at least 8 characters" in r.stderr
    r = app("accounts", "add", "eve", "--db", db, stdin="")
    assert r.returncode == 2 and "no password on standard input" in r.stderr
    assert app("accounts", "add", "eve", "--db", db, stdin="long-enough-pw\n").returncode == 0
    r = app("accounts", "add", "eve", "--db", db, stdin="long-enough-pw\n")
    assert r.returncode == 2 and "'eve' already exists" in r.stderr
    r = app("accounts", "passwd", "mallory", "--db", db, stdin="long-enough-pw\n")
    assert r.returncode == 2 and "unknown account 'mallory' (valid: eve)" in r.stderr
    assert "no accounts" not in app("accounts", "list", "--db", db).stdout


def test_lock_out_through_the_cli_accounts(db):
    assert (
        app(
            "accounts", "add", "dr_lee", "--role", "therapist", "--db", db, stdin="good-password\n"
        ).returncode
        == 0
    )
    auth = AuthService(create_engine_for(db))
    for _ in range(5):
        with pytest.raises(LoginError):
            auth.login("dr_lee", "wrong-password", "10.1.1.1:5")
    with pytest.raises(LoginError, match="locked"):
        auth.login("dr_lee", "good-password", "10.1.1.1:5")
    # passwd from the command line lifts the lock-out
    assert app("accounts", "passwd", "dr_lee", "--db", db, stdin="fresh-password\n").returncode == 0
    assert auth.login("dr_lee", "fresh-password", "10.1.1.1:5")


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def test_run_on_every_interface_without_an_admin_exits_at_once_and_never_binds(db):
    port = _free_port()
    t0 = time.monotonic()
    proc = subprocess.Popen(
        [sys.executable, "-m", "app", "run", "--host", "0.0.0.0", "--port", str(port), "--db", db],
        cwd=ROOT,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    bound = False
    while proc.poll() is None and time.monotonic() - t0 < 90:
        with socket.socket() as s:
            bound = bound or s.connect_ex(("127.0.0.1", port)) == 0
        time.sleep(0.05)
    out, err = proc.communicate(timeout=30)
    assert proc.returncode == 2, out + err
    assert "refusing to listen on 0.0.0.0" in err and "python -m app accounts add NAME --role admin" in err
    assert f"--db {db}" in err
    assert not bound and "Dressing assistant: http" not in out
