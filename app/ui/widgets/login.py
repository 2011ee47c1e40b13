"""The login form of one browser (``client.gui``), its password field masked.

viser's text field has no password mode, so the form keeps what was typed on
the server and shows bullets: each update from the browser is folded into the
hidden value (characters added at the end, or deleted from the end; anything
else replaces it) and the field is set back to bullets.
"""

from __future__ import annotations

from collections.abc import Callable

BULLET = "\u2022"


def fold_password(hidden: str, shown: str) -> str:
    """The password after the browser's field changed to ``shown`` (bullets + what was typed)."""
    k = len(shown) - len(shown.lstrip(BULLET))
    rest = shown[k:]
    if BULLET in rest:  # typed between bullets: start over from what is not a bullet
        return rest.replace(BULLET, "")
    if k > len(hidden):
        return rest
    return hidden[:k] + rest


class LoginForm:
    """Username, password (masked), "Log in"; ``on_login(username, password)`` returns an error or None."""

    def __init__(self, gui, on_login: Callable[[str, str], str | None], note: str = "") -> None:
        self._gui, self._on_login = gui, on_login
        self._password = ""
        self.title = gui.add_markdown("## Dressing assistant: log in")
        self.username = gui.add_text("Username", "")
        self.password = gui.add_text("Password", "", hint="shown as bullets")
        self.password.on_update(self._typed)
        self.button = gui.add_button("Log in", color="green")
        self.button.on_click(lambda _: self.submit())
        self.message = gui.add_markdown(note)
        self.handles = [self.title, self.username, self.password, self.button, self.message]

    def _typed(self, event) -> None:
        if event.client is None:  # our own bullets echoing back
            return
        shown = self.password.value
        self._password = fold_password(self._password, shown)
        masked = BULLET * len(self._password)
        if shown != masked:
            self.password.value = masked

    def submit(self) -> None:
        self.message.content = "Checking ..."
        error = self._on_login(self.username.value.strip(), self._password)
        if error is not None:  # (on success the page replaced this form)
            self._password = ""
            self.password.value = ""
            self.message.content = f"**Not logged in:** {error}"

    def remove(self) -> None:
        for h in self.handles:
            h.remove()
