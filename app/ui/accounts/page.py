"""The admin's Accounts page in one browser (``client.gui``): the accounts, a new one, a new
password, disabling one.

Thin: every action asks the auth service whether the principal logged in at this browser
may manage accounts (a refusal is audited and shown), then calls :mod:`app.auth.admin`, the
rules and the audit that ``python -m app accounts`` uses, with this browser's address as the
client. Passwords are typed into masked fields and never shown or logged.
"""

from __future__ import annotations

import html
import threading
from collections.abc import Callable
from typing import TypeVar

import viser
from sqlalchemy import Engine

from app.auth import admin
from app.auth.policy import ROLES, Principal
from app.auth.service import AuthService
from app.errors import DressingError
from app.ui.widgets.inputs import set_value
from app.ui.widgets.login import MaskedText

T = TypeVar("T")

NONE = "(choose an account)"


def accounts_html(rows: list[admin.AccountRow]) -> str:
    """The accounts as a table, large enough to read from a step back."""
    if not rows:
        return "<p style='font-size:1.1em'>No accounts yet.</p>"
    head = "".join(
        f"<th style='text-align:left;padding:4px 8px'>{h}</th>"
        for h in ("Account", "Role", "Can log in", "Last login")
    )
    body = []
    for r in rows:
        last = "-" if r.last_login is None else f"{r.last_login:%Y-%m-%d %H:%M}"
        state = "yes" if r.active else "<b style='color:#c62828'>disabled</b>"
        cells = (html.escape(r.username), r.role, state, last)
        body.append("<tr>" + "".join(f"<td style='padding:4px 8px'>{c}</td>" for c in cells) + "</tr>")
    return (
        "<table style='font-size:1.05em;border-collapse:collapse;width:100%'>"
        f"<tr>{head}</tr>{''.join(body)}</table>"
    )


class AccountsPage:
    """One admin's Accounts page; ``principal()`` is who is logged in at this browser now."""

    def __init__(
        self,
        client: viser.ClientHandle,
        engine: Engine,
        auth: AuthService,
        principal: Callable[[], Principal | None],
    ) -> None:
        self.client, self.engine, self.auth, self.principal = client, engine, auth, principal
        self._lock = threading.Lock()
        gui = client.gui
        gui.add_markdown("## Accounts")
        self.table = gui.add_html(accounts_html(admin.list_rows(engine)))
        with gui.add_folder("New account"):
            self.new_name = gui.add_text("Username", "")
            self.new_role = gui.add_dropdown("Role", ROLES, initial_value="operator")
            self.new_password = MaskedText(gui, "Password", hint="at least 8 characters, shown as bullets")
            self.add_button = gui.add_button("Add account", color="green")
        with gui.add_folder("Existing account"):
            self.account = gui.add_dropdown("Account", self._names())
            self.reset_to = MaskedText(gui, "New password", hint="at least 8 characters; lifts a lock-out")
            self.reset_button = gui.add_button("Set new password")
            self.disable_button = gui.add_button("Disable account", color="red")
        self.message = gui.add_markdown("")
        self.add_button.on_click(lambda _: self.add())
        self.reset_button.on_click(lambda _: self.reset())
        self.disable_button.on_click(lambda _: self.disable())

    def _names(self) -> tuple[str, ...]:
        return (NONE, *(r.username for r in admin.list_rows(self.engine)))

    def _as_admin(self, target: str) -> Principal:
        return self.auth.authorize(self.principal(), "manage_accounts", target)

    def _client(self, p: Principal) -> str:
        return p.client or f"client {self.client.client_id}"

    def _refresh(self) -> None:
        self.table.content = accounts_html(admin.list_rows(self.engine))
        chosen = self.account.value
        self.account.options = self._names()
        set_value(self.account, chosen if chosen in self.account.options else NONE)

    def _say(self, text: str, ok: bool) -> None:
        self.message.content = f"**{'Done' if ok else 'Not done'}:** {text}"

    def _with_password(self, field: MaskedText, action: Callable[[str], T]) -> T | None:
        """``action(password)``; the field is cleared before any answer shows (the admin may type
        again once it does), and a refusal is said. None when refused."""
        try:
            result = action(field.secret)
        except DressingError as e:
            error: str | None = str(e)
        else:
            error = None
        finally:
            field.clear()
        if error is not None:
            self._say(error, False)
            return None
        return result

    def add(self) -> None:
        with self._lock:
            name = self.new_name.value.strip()

            def add(password: str) -> admin.AccountRow:
                p = self._as_admin(f"account:{name}")
                return admin.add_account(
                    self.engine, name, self.new_role.value, password, p.username, self._client(p)
                )

            row = self._with_password(self.new_password, add)
            if row is None:
                return
            set_value(self.new_name, "")
            self._refresh()
            self._say(f"account {row.username!r} ({row.role}) created.", True)

    def _chosen(self) -> str | None:
        name = self.account.value
        if name == NONE:
            self._say("choose an account first.", False)
            return None
        return name

    def reset(self) -> None:
        with self._lock:
            name = self._chosen()
            if name is None:
                return

            def reset(password: str) -> bool:
                p = self._as_admin(f"account:{name}")
                admin.reset_password(self.engine, name, password, p.username, self._client(p))
                return True

            if self._with_password(self.reset_to, reset) is None:
                return
            self._refresh()
            self._say(f"new password set for {name!r} (a lock-out is lifted).", True)

    def disable(self) -> None:
        with self._lock:
            name = self._chosen()
            if name is None:
                return
            try:
                p = self._as_admin(f"account:{name}")
                if name == p.username:
                    self._say("you cannot disable the account you are logged in with.", False)
                    return
                admin.disable(self.engine, name, p.username, self._client(p))
                self.auth.end_sessions_of(name, f"the account was disabled by {p.username}")
            except DressingError as e:
                self._say(str(e), False)
                return
            self._refresh()
            self._say(f"account {name!r} disabled (kept on record; nobody can log in with it).", True)

    def close(self) -> None:
        pass  # the gate clears the GUI
