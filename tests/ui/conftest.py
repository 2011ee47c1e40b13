"""Fixtures of the UI tests: a browser without a browser, speaking viser's own websocket protocol."""

from __future__ import annotations

import threading

import pytest


class WireBrowser:
    """Connects as viser's page does (the version subprotocol, a first camera message), decodes
    every window the server sends (zstd-compressed msgpack) and can send what the page sends when
    a field is typed into or a button pressed. Cheap enough for the gate's tests, which need what a
    browser receives (the scene hidden) and the browser's real address, not rendering."""

    def __init__(self, port: int) -> None:
        import viser
        from viser import _messages
        from websockets.sync.client import connect

        self._messages = _messages
        self.ws = connect(f"ws://127.0.0.1:{port}", subprotocols=[f"viser-v{viser.__version__}"])
        self.messages: list[dict] = []
        self._lock = threading.Lock()
        self._thread = threading.Thread(target=self._receive, daemon=True)
        self._thread.start()
        self.send(
            _messages.ViewerCameraMessage(
                (1.0, 0.0, 0.0, 0.0),
                (3.0, 0.0, 1.5),
                1.0,
                0.01,
                100.0,
                600,
                800,
                (0.0, 0.0, 1.0),
                (0.0, 0.0, 1.0),
            )
        )

    @property
    def local_address(self) -> str:
        host, port = self.ws.socket.getsockname()[:2]
        return f"{host}:{port}"

    def send(self, message) -> None:
        import msgspec

        self.ws.send(msgspec.msgpack.encode(message.as_serializable_dict()))

    def set_value(self, handle, value) -> None:
        """As the page does when the user types into a field or presses a button."""
        self.send(self._messages.GuiUpdateMessage(handle._impl.uuid, {"value": value}))

    def _receive(self) -> None:
        import msgspec
        import zstandard

        dctx = zstandard.ZstdDecompressor()
        try:
            for raw in self.ws:
                size, csize = int.from_bytes(raw[:8], "little"), int.from_bytes(raw[8:16], "little")
                inner = msgspec.msgpack.decode(dctx.decompress(raw[16 : 16 + csize], max_output_size=size))
                with self._lock:
                    self.messages.extend(inner["messages"])
        except Exception:  # noqa: BLE001 - closed
            return

    def root_visibility(self) -> list[bool]:
        """Every "show or hide the whole scene" this browser was sent, in order."""
        with self._lock:
            return [
                m["visible"]
                for m in self.messages
                if m["type"] == "SetSceneNodeVisibilityMessage" and m["name"] == ""
            ]

    def close(self) -> None:
        self.ws.close()
        self._thread.join(5.0)


@pytest.fixture
def wire_browser():
    """``wire_browser(port) -> WireBrowser``: a websocket client of a viser server on 127.0.0.1,
    closed after the test."""
    opened: list[WireBrowser] = []

    def open_(port: int) -> WireBrowser:
        opened.append(WireBrowser(port))
        return opened[-1]

    yield open_
    for w in opened:
        w.close()
