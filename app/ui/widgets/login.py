"""The login form of one browser (``client.gui``), its password field masked.

viser's text field has no password mode, so the form keeps what was typed on
the server and shows bullets: each update from the browser is folded into the
hidden value (characters added at the end, or deleted from the end; anything
else replaces it) and the field is set back to bullets.
"""

from __future__ import annotations

from collections.abc import Callable

import viser

from app.ui.widgets.inputs import set_value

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


class MaskedText:
    """A text field that shows bullets; :attr:`secret` is what was typed (kept on the server)."""

    def __init__(self, gui: viser.GuiApi, label: str, hint: str = "shown as bullets") -> None:
        self.secret = ""
        self.field = gui.add_text(label, "", hint=hint)
        self.field.on_update(self._typed)

    def _typed(self, event: viser.GuiEvent[viser.GuiTextHandle]) -> None:
        if event.client is None:  # our own bullets echoing back
            return
        shown = self.field.value
        self.secret = fold_password(self.secret, shown)
        masked = BULLET * len(self.secret)
        if shown != masked:
            set_value(self.field, masked)

    def clear(self) -> None:
        self.secret = ""
        set_value(self.field, "")


class LoginForm:
    """Username, password (masked), "Log in"; ``on_login(username, password)`` returns an error or None."""

    def __init__(self, gui: viser.GuiApi, on_login: Callable[[str, str], str | None], note: str = "") -> None:
        self._gui, self._on_login = gui, on_login
        self.title = gui.add_markdown("## Dressing assistant: log in")
        self.username = gui.add_text("Username", "")
        self._masked = MaskedText(gui, "Password")
        self.password = self._masked.field
        self.button = gui.add_button("Log in", color="green")
        self.button.on_click(lambda _: self.submit())
        self.message = gui.add_markdown(note)
        self.handles: list[viser.GuiMarkdownHandle | viser.GuiTextHandle | viser.GuiButtonHandle] = [
            self.title,
            self.username,
            self.password,
            self.button,
            self.message,
        ]

    def submit(self) -> None:
        self.message.content = "Checking ..."
        error = self._on_login(self.username.value.strip(), self._masked.secret)
        if error is not None:  # (on success the page replaced this form)
            self._masked.clear()
            self.message.content = f"**Not logged in:** {error}"

    def remove(self) -> None:
        for h in self.handles:
            h.remove()
