"""What a viser scene sends to its browsers, for tests that no unchanged thing is sent again."""

from __future__ import annotations

from collections.abc import Callable

import pytest


class SentMessages:
    """The scene messages a viser server sends to its browsers (every scene message goes this way)."""

    def __init__(self, monkeypatch, scene) -> None:
        self.messages: list[object] = []
        queue = scene._queue_scene_message
        monkeypatch.setattr(scene, "_queue_scene_message", lambda m: (self.messages.append(m), queue(m)))

    def take(self) -> list[tuple[str, str]]:
        """(message type, node name) of what was sent since the last take."""
        out = [(type(m).__name__, getattr(m, "name", "")) for m in self.messages]
        self.messages.clear()
        return out


@pytest.fixture
def sent_messages(monkeypatch) -> Callable[[object], SentMessages]:
    """Records what a scene (``server.scene``) sends from now on: ``sent_messages(scene).take()``."""
    return lambda scene: SentMessages(monkeypatch, scene)
