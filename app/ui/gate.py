"""Who sees what in each browser: the login, then the pages the account's role may open.

With no account in the database and a loopback bind the app is open: every browser goes
straight in as ``local`` (the ``make run`` default). Otherwise a browser sees only the
login form (:class:`~app.ui.widgets.login.LoginForm`) until it logs in; then a page
chooser with the pages its role may open. A session idle longer than the auth service's
timeout is ended by :meth:`Gate.tick` (the browser is back at the login, told why); a
closed browser logs out. Everything is audited by :class:`~app.auth.service.AuthService`.

The live scene (the person's skeleton and body are health data) is sent only to browsers
whose role may see the live session (``view_live_session``, app.auth.policy): the gate makes
a browser a member of the live scene (:class:`~app.ui.scene.shared.SharedScene`) as it logs
in, and takes it out as it logs out, times out or closes.
"""

from __future__ import annotations

import threading
from collections.abc import Callable
from dataclasses import dataclass
from typing import TYPE_CHECKING, Protocol, runtime_checkable

import viser

from app.auth.policy import OPEN, Principal
from app.auth.service import LOCAL, AuthService, AuthSession, AuthSettings
from app.errors import LoginError
from app.ui.widgets.login import LoginForm

if TYPE_CHECKING:
    from app.session.recorder import Recorder
    from app.ui.run import Session


class Page(Protocol):
    """A page the gate opened in a browser; it may also have ``poll()``, called about once a second."""

    def close(self) -> None:
        """Its own cleanup (its 3D nodes, its threads); the gate clears the browser's GUI."""


@runtime_checkable
class Polled(Page, Protocol):
    """A page that refreshes itself (someone else's changes): :meth:`Gate.tick` calls ``poll()``."""

    def poll(self) -> None: ...


class LiveViewers(Protocol):
    """The live scene's members (:class:`~app.ui.scene.shared.SharedScene`)."""

    def join(self, client: viser.ClientHandle) -> None: ...
    def leave(self, client_id: int) -> None: ...


LIVE_ACTION = "view_live_session"
"""The policy action a browser needs to be sent the live scene."""


class GateAuth(Protocol):
    """What the gate asks of the auth service (:class:`AuthService`; without a database, ``_OpenAuth``)."""

    @property
    def settings(self) -> AuthSettings: ...
    def open_principal(self, client: str) -> Principal | None: ...
    def login(self, username: str, password: str, client: str) -> AuthSession: ...
    def check(self, token: str | None, touch: bool = True) -> AuthSession | None: ...
    def logout(self, token: str, why: str = "") -> None: ...
    def ended_why(self, token: str) -> str: ...


PageFactory = Callable[[viser.ClientHandle, Callable[[], Principal | None], Callable[[], None]], Page]
"""(client, current principal, log out) -> the page in that browser."""


@dataclass(frozen=True)
class PageSpec:
    name: str
    action: str
    """The policy action a role needs to open it (app.auth.policy)."""
    factory: PageFactory


def client_address(server: viser.ViserServer, client: viser.ClientHandle) -> str:
    """The browser's address and port as viser's websocket saw it ("127.0.0.1:53122").

    viser 1.1 has no public way to read it: this is the one place that reaches into its
    websocket server, and tests/ui/test_gate.py fails loudly if viser changes that. A
    connection already gone is named by its client id.
    """
    try:
        conn = server._websock_server._live_connections[client.client_id]
        host, port = conn.remote_address[:2]
        return f"{host}:{port}"
    except KeyError:  # closed between its connect callback and here
        return f"client {client.client_id}"
    except AttributeError:  # viser changed: the audit still names the client, and says why not more
        print("warning: viser no longer exposes the client's address; audited by client id", flush=True)
        return f"client {client.client_id}"


@dataclass
class _Browser:
    client: viser.ClientHandle
    address: str
    token: str | None = None
    principal: Principal | None = None
    page: Page | None = None
    page_name: str = ""
    login: LoginForm | None = None
    chooser: viser.GuiDropdownHandle[str] | None = None


class Gate:
    def __init__(
        self,
        server: viser.ViserServer,
        auth: GateAuth,
        pages: list[PageSpec],
        live: LiveViewers | None = None,
        live_action: str = LIVE_ACTION,
    ) -> None:
        self.server, self.auth, self.pages = server, auth, pages
        self.live, self.live_action = live, live_action
        self.warning = ""
        self._browsers: dict[int, _Browser] = {}
        self._lock = threading.RLock()
        server.on_client_connect(self._connected)
        server.on_client_disconnect(self._disconnected)

    # ------------------------------------------------------------------ connections
    def _connected(self, client: viser.ClientHandle) -> None:
        b = _Browser(client, client_address(self.server, client))
        with self._lock:
            self._browsers[client.client_id] = b
        open_as = self.auth.open_principal(b.address)
        if open_as is not None:
            b.principal = open_as
            self._enter(b)
        else:
            self._show_login(b)

    def _disconnected(self, client: viser.ClientHandle) -> None:
        with self._lock:
            b = self._browsers.pop(client.client_id, None)
        if b is None:
            return
        if self.live is not None:
            self.live.leave(client.client_id)
        if b.page is not None:
            b.page.close()
        if b.token is not None:
            self.auth.logout(b.token, "browser closed")

    def principal_of(self, client_id: int) -> Principal | None:
        """The principal of a browser now (None once its session expired or it logged out)."""
        b = self._browsers.get(client_id)
        if b is None or b.principal is None:
            return None
        if b.token is not None and self.auth.check(b.token) is None:
            return None
        return b.principal

    # ------------------------------------------------------------------------ login
    def _show_login(self, b: _Browser, note: str = "") -> None:
        # The live scene is not sent to it (Gate.live); anything else in viser's scene, which is
        # one for every browser, is hidden in this one until it logs in.
        b.client.scene.set_global_visibility(False)

        def attempt(username: str, password: str) -> str | None:
            try:
                session = self.auth.login(username, password, b.address)
            except LoginError as e:
                return str(e)
            b.token, b.principal = session.token, session.principal
            self._enter(b)
            return None

        b.login = LoginForm(b.client.gui, attempt, note)

    def _enter(self, b: _Browser) -> None:
        p = b.principal
        assert p is not None
        with self._lock:
            if self._browsers.get(b.client.client_id) is not b:
                return  # closed meanwhile: its disconnect came first, nothing to show it
            b.client.scene.set_global_visibility(True)
            if self.live is not None and p.may(self.live_action):
                self.live.join(b.client)  # the whole live scene now, and every change after
        allowed = [s for s in self.pages if p.may(s.action)]
        if not allowed:
            b.client.gui.reset()
            b.client.gui.add_markdown(f"Logged in as **{p.username}** ({p.role}): no page for this role.")
            return
        self._open(b, allowed[0].name)

    def _header(self, b: _Browser, name: str) -> None:
        """Who is logged in, Log out, and the pages this role may open."""
        p = b.principal
        assert p is not None
        gui = b.client.gui
        if b.token is not None:
            gui.add_markdown(f"Logged in as **{p.username}** ({p.role})")
            gui.add_button("Log out").on_click(lambda _: self.logout(b))
        names = tuple(s.name for s in self.pages if p.may(s.action))
        if len(names) > 1:
            chooser = b.chooser = gui.add_dropdown("Page", names, initial_value=name)
            chooser.on_update(lambda _: self._open(b, chooser.value))

    def _open(self, b: _Browser, name: str) -> None:
        with self._lock:
            if self._browsers.get(b.client.client_id) is not b:
                return  # closed meanwhile: its disconnect has closed what it had
            if b.page is not None and b.page_name == name:
                return
            self._close_page(b)
            b.client.gui.reset()
            b.login = None
            self._header(b, name)
            spec = next(s for s in self.pages if s.name == name)
            b.page_name = name
            b.page = spec.factory(
                b.client, lambda: self.principal_of(b.client.client_id), lambda: self.logout(b)
            )

    def _close_page(self, b: _Browser) -> None:
        if b.page is not None:
            b.page.close()
        b.page, b.page_name = None, ""

    def logout(self, b: _Browser, note: str = "Logged out.") -> None:
        with self._lock:
            if b.token is not None:
                self.auth.logout(b.token)
            b.token = b.principal = None
            if self.live is not None:
                self.live.leave(b.client.client_id)  # no more of it, and its scene cleared
            self._close_page(b)
            b.client.gui.reset()
            cam = self.server.initial_camera  # a page may have turned the view to its own corner
            b.client.camera.position, b.client.camera.look_at = cam.position, cam.look_at
            self._show_login(b, note)

    # ------------------------------------------------------------------------- tick
    def tick(self) -> None:
        """End expired sessions and let pages refresh (call about once a second)."""
        with self._lock:
            browsers = list(self._browsers.values())
        for b in browsers:
            if b.token is not None and self.auth.check(b.token, touch=False) is None:
                why = self.auth.ended_why(b.token)
                b.token = None
                minutes = self.auth.settings.idle_timeout_s / 60
                self.logout(
                    b, why or f"Your session ended after {minutes:.0f} min without use: log in again."
                )
                continue
            if isinstance(b.page, Polled):
                b.page.poll()


TICK_S = 1.0  # [s] idle sessions are ended and pages refreshed this often


class GateTicker:
    """Calls :meth:`Gate.tick` on its own thread until :meth:`close`."""

    def __init__(self, gate: Gate) -> None:
        self.gate = gate
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, name="gate-ticker", daemon=True)
        self._thread.start()

    def _run(self) -> None:
        while not self._stop.wait(TICK_S):
            try:
                self.gate.tick()
            except Exception as e:  # a database hiccup must not end the ticking: say it, go on
                print(f"warning: login sessions could not be checked: {e}", flush=True)

    def close(self) -> None:
        self._stop.set()
        self._thread.join(5.0)


def start_gate(
    run: Session,
    host: str,
    db: str | None,
    recorder: Recorder,
    console: PageFactory,
    live: LiveViewers | None = None,
) -> Gate:
    """The gate of ``python -m app run``: accounts and audit in the app's database (``--db``),
    the console for roles that run episodes, the therapist workspace for every role (read-only
    for operators), the live scene (``live``) for roles that may see the live session. Ticks
    until the run's session closes."""
    from app.auth.binding import is_loopback
    from app.storage.db import create_engine_for, init_db
    from app.ui.accounts.page import AccountsPage
    from app.ui.therapist.page import TherapistPage
    from app.workspace.service import Workspace

    engine = recorder.engine
    warning = ""
    if engine is None:
        try:
            engine = create_engine_for(db)
            init_db(engine)
        except Exception as e:  # the binding check passed on loopback: run open, and say so
            engine = None
            warning = f"warning: no database for logins ({e}); the app runs open on loopback"
    pages = [PageSpec("Operator console", "run_episodes", console)]
    auth: GateAuth
    if engine is not None:
        auth = service = AuthService(engine, loopback=is_loopback(host))
        workspace = Workspace(engine, service)
        pages.append(
            PageSpec(
                "Therapist workspace", "view_limits", lambda c, p, out: TherapistPage(c, workspace, p, out)
            )
        )
        from app.ui.replay import in_app as replay

        pages.append(PageSpec(replay.TITLE, replay.ACTION, replay.page_factory(engine)))
        pages.append(
            PageSpec("Accounts", "manage_accounts", lambda c, p, out: AccountsPage(c, engine, service, p))
        )
    else:
        auth = _OpenAuth()
    assert run.server is not None  # started by the run's session
    gate = Gate(run.server, auth, pages, live)
    gate.warning = warning
    ticker = GateTicker(gate)
    run.closers.append(ticker.close)
    return gate


class _OpenAuth:
    """Without a database on loopback: everyone is ``local`` (as before accounts existed)."""

    settings = AuthSettings()

    def open_principal(self, client: str) -> Principal:
        return Principal(LOCAL, OPEN, client)

    def login(self, username: str, password: str, client: str) -> AuthSession:
        raise LoginError("no database for logins: the app is open on loopback")  # never asked: all are open

    def check(self, token: str | None, touch: bool = True) -> AuthSession | None:
        return None

    def logout(self, token: str, why: str = "") -> None:
        pass

    def ended_why(self, token: str) -> str:
        return ""
