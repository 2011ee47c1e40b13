"""The gate through viser's real protocol (no browser): the browser's address, the scene hidden
until login, idle expiry on an injected clock, the admin's Accounts page, and the live person
sent only to browsers logged in with a role that may see it."""

from __future__ import annotations

import time
from datetime import UTC, datetime, timedelta

import pytest
from sqlmodel import Session, select

from app.auth.service import AuthService
from app.storage.accounts import create_account
from app.storage.db import create_engine_for, init_db
from app.storage.models import AuditEvent
from app.ui.accounts.page import AccountsPage
from app.ui.gate import Gate, PageSpec
from app.ui.widgets.login import BULLET

viser = pytest.importorskip("viser")


def wait_for(condition, what: str, timeout_s: float = 30.0) -> None:
    end = time.monotonic() + timeout_s
    while not condition():
        assert time.monotonic() < end, f"timed out waiting for {what}"
        time.sleep(0.02)


class _Page:
    def __init__(self, name: str, opened: list) -> None:
        opened.append(name)

    def close(self) -> None:
        pass


def _browse(gate, server, wire_browser):
    """A new browser on the gate's server: (its wire, the gate's record of it)."""
    before = set(gate._browsers)
    w = wire_browser(server.get_port())
    wait_for(lambda: set(gate._browsers) - before, "the gate to see the browser")
    (cid,) = set(gate._browsers) - before
    return w, gate._browsers[cid]


@pytest.fixture
def app(tmp_path, wire_browser):
    engine = create_engine_for(f"sqlite:///{tmp_path / 'gate.sqlite'}")
    init_db(engine)
    with Session(engine) as s:
        create_account(s, "ada", "correct horse", "admin")
        create_account(s, "olly", "operator pw 1", "operator")
    clock = {"now": datetime(2026, 12, 16, 9, 0, tzinfo=UTC)}
    auth = AuthService(engine, now=lambda: clock["now"])
    server = viser.ViserServer(host="127.0.0.1", port=0, verbose=False)
    opened: list[str] = []
    pages = [
        PageSpec("Operator console", "run_episodes", lambda c, p, out: _Page("console", opened)),
        PageSpec("Accounts", "manage_accounts", lambda c, p, out: AccountsPage(c, engine, auth, p)),
    ]
    gate = Gate(server, auth, pages)

    yield engine, clock, gate, lambda: _browse(gate, server, wire_browser), opened
    server.stop()


def _log_in(w, b, username: str, password: str) -> None:
    wait_for(lambda: b.login is not None, "the login form")
    form = b.login
    w.set_value(form.username, username)
    w.set_value(form.password, password)  # the page sends what was typed; the server keeps it
    wait_for(
        lambda: form.username.value == username and form.password.value == BULLET * len(password), "typing"
    )
    w.set_value(form.button, True)
    wait_for(lambda: b.page is not None or "Not logged in" in form.message.content, "the login")


def _audit(engine, action: str) -> list[AuditEvent]:
    with Session(engine) as s:
        return list(s.exec(select(AuditEvent).where(AuditEvent.action == action)))


def test_the_browsers_address_comes_from_viser(app):
    """The one place that reads a private viser attribute: this fails if viser changes it."""
    _, _, _, browse, _ = app
    w, b = browse()
    assert b.address == w.local_address, "the audit names the browser's real address and port"


def test_the_scene_is_hidden_until_login_and_again_when_the_session_expires(app):
    engine, clock, gate, browse, opened = app
    w, b = browse()
    wait_for(lambda: w.root_visibility() == [False], "the scene hidden at the login")
    _log_in(w, b, "ada", "correct horse")
    assert b.principal.username == "ada" and opened == ["console"]
    wait_for(lambda: w.root_visibility()[-1] is True, "the scene shown after login")
    clock["now"] += timedelta(minutes=29)
    gate.tick()
    assert b.principal is not None, "29 min idle: still logged in"
    clock["now"] += timedelta(minutes=2)  # 31 min since the login, the last use
    gate.tick()
    assert b.principal is None and b.login is not None
    assert "30 min without use" in b.login.message.content
    wait_for(lambda: w.root_visibility()[-1] is False, "the scene hidden again")
    (expired,) = _audit(engine, "expired")
    assert expired.who == "ada" and expired.client == w.local_address


def test_an_admin_manages_accounts_in_the_browser_with_the_rules_and_audit_of_the_cli(app):
    engine, clock, gate, browse, _ = app
    w_olly, olly = browse()
    _log_in(w_olly, olly, "olly", "operator pw 1")
    assert olly.chooser is None, "an operator has one page: no Accounts"
    w, b = browse()
    _log_in(w, b, "ada", "correct horse")
    w.set_value(b.chooser, "Accounts")
    wait_for(lambda: isinstance(b.page, AccountsPage), "the Accounts page")
    page = b.page

    def press(button) -> str:
        before = page.message.content
        page.message.content = ""
        w.set_value(button, True)
        wait_for(lambda: page.message.content, "an answer")
        return page.message.content or before

    w.set_value(page.new_name, "tess")
    w.set_value(page.new_role, "therapist")
    w.set_value(page.new_password.field, "short")
    wait_for(lambda: page.new_password.secret == "short", "typing")
    assert "at least 8 characters" in press(page.add_button)
    w.set_value(page.new_password.field, "long enough")
    wait_for(lambda: page.new_password.secret == "long enough", "typing")
    assert "'tess' (therapist) created" in press(page.add_button)
    assert "tess" in page.table.content and page.new_password.field.value == ""
    w.set_value(page.new_name, "tess")
    w.set_value(page.new_password.field, "another one")
    wait_for(lambda: page.new_password.secret == "another one", "typing")
    assert "already exists" in press(page.add_button)
    (added,) = _audit(engine, "account_add")
    assert (added.who, added.client, added.target) == ("ada", w.local_address, "account:tess")

    w.set_value(page.account, "olly")
    w.set_value(page.reset_to.field, "a new password")
    wait_for(lambda: page.account.value == "olly" and page.reset_to.secret == "a new password", "typing")
    assert "new password set for 'olly'" in press(page.reset_button)
    assert "disabled" in press(page.disable_button)
    assert "disabled" in page.table.content
    gate.tick()
    assert olly.principal is None and "disabled by ada" in olly.login.message.content
    assert [e.who for e in _audit(engine, "account_passwd")] == ["ada"]
    assert [e.target for e in _audit(engine, "account_disable")] == ["account:olly"]
    w.set_value(page.account, "ada")
    wait_for(lambda: page.account.value == "ada", "choosing")
    assert "cannot disable the account you are logged in with" in press(page.disable_button)


def test_an_operator_on_the_accounts_page_is_refused_and_the_refusal_audited(app):
    """Reached some other way (a stale page after a role change): every action asks again."""
    from types import SimpleNamespace

    from app.auth.policy import Principal

    engine, _, gate, _, _ = app
    operator = Principal("olly", "operator", "127.0.0.1:5")
    browser = SimpleNamespace(gui=gate.server.gui, client_id=0)
    page = AccountsPage(browser, engine, gate.auth, lambda: operator)
    page.new_name.value = "mallory"
    page.new_password.secret = "long enough"
    page.add()
    assert "may not manage accounts" in page.message.content and "mallory" not in page.table.content
    (refused,) = _audit(engine, "refused")
    assert (refused.who, refused.target) == ("olly", "account:mallory")


def test_the_password_field_is_cleared_before_the_answer_shows(app):
    """The admin types again once the answer shows; a clear after it would wipe what they typed."""
    from types import SimpleNamespace

    from app.auth.policy import Principal

    engine, _, gate, _, _ = app
    admin_ = Principal("ada", "admin", "127.0.0.1:5")
    browser = SimpleNamespace(gui=gate.server.gui, client_id=0)
    page = AccountsPage(browser, engine, gate.auth, lambda: admin_)
    secrets_when_answered: list[str] = []
    say = page._say
    page._say = lambda text, ok: (secrets_when_answered.append(page.new_password.secret), say(text, ok))[-1]
    page.new_name.value = "tess"
    page.new_password.secret = "short"
    page.add()  # refused: too short
    page.new_name.value = "tess"
    page.new_password.secret = "long enough"
    page.add()  # created
    assert "created" in page.message.content
    assert secrets_when_answered == ["", ""]
    page.reset_to.secret = "short"
    page.account.value = "tess"
    page.reset()
    assert "at least 8 characters" in page.message.content and secrets_when_answered[-1] == ""


@pytest.fixture
def live_gate(tmp_path, wire_browser):
    """``live_gate(live_action) -> (gate, SceneView of the live scene, browse, clock)``: accounts
    ada (admin) and olly (operator), the person drawn before any browser came."""
    from app.body.person import PersonModel, Placement
    from app.ui.gate import LIVE_ACTION
    from app.ui.scene import SceneView
    from app.ui.scene.shared import SharedScene

    engine = create_engine_for(f"sqlite:///{tmp_path / 'live.sqlite'}")
    init_db(engine)
    with Session(engine) as s:
        create_account(s, "ada", "correct horse", "admin")
        create_account(s, "olly", "operator pw 1", "operator")
    servers = []
    clock = {"now": datetime(2026, 12, 16, 9, 0, tzinfo=UTC)}

    def make(live_action: str = LIVE_ACTION):
        server = viser.ViserServer(host="127.0.0.1", port=0, verbose=False)
        servers.append(server)
        live = SharedScene()
        view = SceneView(live.target(), load_robot=False)
        joints = PersonModel(1.62, seated=True).skeleton(Placement(1.0, 0.0, 0.0))
        view.set_person(joints)
        view.set_skeleton(joints, "stopped")
        pages = [PageSpec("Operator console", "run_episodes", lambda c, p, out: _Page("console", []))]
        auth = AuthService(engine, now=lambda: clock["now"])
        gate = Gate(server, auth, pages, live, live_action)

        return gate, view, lambda: _browse(gate, server, wire_browser), clock

    yield make
    for server in servers:
        server.stop()


def _person_sent(
    w, since: int = 0, nodes: tuple[str, ...] = ("/person", "/skeleton")
) -> list[tuple[str, str]]:
    """(type, name) of every message about the person's body (/person) or skeleton a browser got."""
    with w._lock:
        got = w.messages[since:]
    return [(m["type"], m["name"]) for m in got if str(m.get("name", "")).startswith(nodes)]


def _created(w) -> set[str]:
    return {n for t, n in _person_sent(w) if t not in ("SceneNodeUpdateMessage", "RemoveSceneNodeMessage")}


def _move(view, x: float) -> None:
    from app.body.person import PersonModel, Placement

    joints = PersonModel(1.62, seated=True).skeleton(Placement(x, 0.1, 0.0))
    view.set_person(joints)
    view.set_skeleton(joints, "stopped")


def test_the_live_person_goes_only_to_logged_in_browsers_and_stops_at_logout_or_timeout(live_gate):
    """A raw websocket client (anyone who can reach the port) is sent nothing of the person."""
    gate, view, browse, clock = live_gate()
    w_anon, anon = browse()
    wait_for(lambda: anon.login is not None, "the login form")
    _move(view, 0.9)  # the person moves while this browser is at the login
    w_ada, ada = browse()
    _log_in(w_ada, ada, "ada", "correct horse")
    wait_for(lambda: {"/person/head", "/skeleton/joints"} <= _created(w_ada), "the person, after login")
    assert _person_sent(w_anon) == [], "before login: no /person, no /skeleton, not even the backlog"
    assert _person_sent(w_anon, nodes=("/robot", "/floor", "/lights")) == [], "nor the rest of the scene"

    _log_in(w_anon, anon, "olly", "operator pw 1")  # logs in later: the whole scene at once
    wait_for(lambda: _created(w_anon) == _created(w_ada), "the same nodes as the other browser")
    _move(view, 0.8)
    at = len(w_anon.messages)
    wait_for(lambda: _person_sent(w_anon, at), "the move, to both")

    gate.logout(ada)
    wait_for(lambda: ("RemoveSceneNodeMessage", "/person") in _person_sent(w_ada), "ada's scene cleared")
    wait_for(lambda: ("RemoveSceneNodeMessage", "/skeleton") in _person_sent(w_ada), "... skeleton too")
    out_at, at = len(w_ada.messages), len(w_anon.messages)
    _move(view, 0.7)
    wait_for(lambda: _person_sent(w_anon, at), "the move, to the browser still logged in")
    assert _person_sent(w_ada, out_at) == [], "logged out: sent nothing more"

    clock["now"] += timedelta(minutes=20)
    _log_in(w_ada, ada, "ada", "correct horse")  # back: the whole scene again
    wait_for(lambda: _person_sent(w_ada, out_at), "ada's scene again")
    clock["now"] += timedelta(minutes=11)  # olly's session ends unused (31 min), ada's does not
    gate.tick()
    assert anon.principal is None and ada.principal is not None
    wait_for(lambda: ("RemoveSceneNodeMessage", "/person") in _person_sent(w_anon), "olly's scene cleared")
    out_at, at = len(w_anon.messages), len(w_ada.messages)
    _move(view, 0.6)
    wait_for(lambda: _person_sent(w_ada, at), "the move, to ada")
    assert _person_sent(w_anon, out_at) == [], "timed out: sent nothing more"


def test_a_role_that_may_not_see_the_live_session_is_sent_none_of_it(live_gate):
    gate, view, browse, _ = live_gate("manage_accounts")  # here only admins may see the live session
    w_olly, olly = browse()
    _log_in(w_olly, olly, "olly", "operator pw 1")
    assert olly.page is not None, "logged in, on the console"
    w_ada, ada = browse()
    _log_in(w_ada, ada, "ada", "correct horse")
    wait_for(lambda: "/person/head" in _created(w_ada), "the admin's person")
    _move(view, 0.8)
    at = len(w_ada.messages)
    wait_for(lambda: _person_sent(w_ada, at), "the move, to the admin")
    assert _person_sent(w_olly) == [], "the operator is sent nothing of the person"


def test_in_the_open_app_every_browser_sees_the_live_person_at_once(live_gate):
    from app.ui.gate import _OpenAuth

    gate, view, browse, _ = live_gate()
    gate.auth = _OpenAuth()  # no database: loopback, everyone is local (``make run``)
    (w1, b1), (w2, _) = browse(), browse()
    assert b1.login is None and b1.principal.username == "local"
    wait_for(lambda: "/person/head" in _created(w1) and _created(w1) == _created(w2), "both, no login")


def test_a_browser_that_closed_before_its_login_finished_gets_no_live_scene_and_no_page(live_gate):
    """Else the live scene would be drawn for a closed connection for as long as the app runs."""
    from app.auth.policy import Principal

    gate, _, browse, _ = live_gate()
    w, b = browse()
    wait_for(lambda: b.login is not None, "the login form")
    w.close()
    wait_for(lambda: b.client.client_id not in gate._browsers, "the gate to see it close")
    b.principal = Principal("olly", "operator", b.address)
    gate._enter(b)  # the login's answer, arriving after the close
    assert b.client.client_id not in gate.live.member_ids
    assert b.page is None, "nor is a page opened (the console would draw its panel for ever)"
