"""The person's screen page: a small HTTP server beside viser (DESIGN section 5a).

viser serves only its own client, so the page for a monitor that faces the
person is served here: ``static/screen/`` (HTML, CSS, JS), the fonts and icons
of ``static/``, the current prompt as JSON at ``/state`` and every new prompt
pushed at once as Server-Sent Events on ``/events`` (the page shows it within
a frame of its arrival; the browser reconnects by itself after a network
blip). The page has no controls: nothing served here can move the robot.
"""

from __future__ import annotations

import errno
import json
import threading
from http import HTTPStatus
from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer
from pathlib import Path
from urllib.parse import urlsplit

from app.errors import DressingError
from app.paths import STATIC_DIR
from app.screen.state import ScreenState

DEFAULT_PORT = 8090  # the replay app takes 8081
KEEPALIVE_S = 10.0  # [s] an SSE comment this often keeps proxies and the browser's connection open
SERVED_DIRS = ("screen", "fonts", "icons")
CONTENT_TYPES = {
    ".html": "text/html; charset=utf-8",
    ".css": "text/css; charset=utf-8",
    ".js": "text/javascript; charset=utf-8",
    ".json": "application/json",
    ".ttf": "font/ttf",
    ".svg": "image/svg+xml",
    ".txt": "text/plain; charset=utf-8",
}


class ScreenPageError(DressingError):
    """The person's screen page cannot be served (its port is taken, say)."""


class ScreenServer:
    """Serves the person's screen page and pushes each prompt to every open page.

    ``publish`` may be called from any thread; it never blocks on a slow page.
    """

    def __init__(self, host: str = "127.0.0.1", port: int = DEFAULT_PORT, static_dir: Path = STATIC_DIR):
        self._static = static_dir.resolve()
        self._state = ScreenState()
        self._changed = threading.Condition()
        self._closing = False
        if not 0 <= port <= 65535:
            raise ScreenPageError(f"--screen-port must be in [0, 65535] (0: any free port); got {port}")
        try:
            self._httpd = _Server((host, port), _handler_for(self))
        except OSError as e:
            why = "the port is taken" if e.errno == errno.EADDRINUSE else e.strerror
            raise ScreenPageError(
                f"the person's screen page cannot listen on {host}:{port}: {why} "
                "(choose another port with --screen-port, or 0 for any free one)"
            ) from e
        self._thread = threading.Thread(target=self._httpd.serve_forever, name="screen-page", daemon=True)

    @property
    def url(self) -> str:
        host, port = self._httpd.server_address[:2]
        return f"http://{host!s}:{port}/"

    @property
    def state(self) -> ScreenState:
        with self._changed:
            return self._state

    def start(self) -> ScreenServer:
        self._thread.start()
        return self

    def publish(self, state: ScreenState) -> ScreenState:
        """Show ``state`` on every page (the counter ``seq`` is set here); unchanged screens send nothing."""
        with self._changed:
            if state.with_seq(self._state.seq) == self._state:
                return self._state
            self._state = state.with_seq(self._state.seq + 1)
            self._changed.notify_all()
            return self._state

    def wait_newer(self, seq: int, timeout: float) -> ScreenState | None:
        """The state once its counter passes ``seq``, or None after ``timeout`` or when closing."""
        with self._changed:
            self._changed.wait_for(lambda: self._closing or self._state.seq > seq, timeout)
            return None if self._closing or self._state.seq <= seq else self._state

    def file(self, url_path: str) -> Path | None:
        """The static file a URL path names, if it is one that is served (no way out of ``static/``)."""
        parts = [p for p in url_path.split("/") if p]
        if not parts:
            parts = ["screen", "index.html"]
        elif len(parts) == 1:
            parts = ["screen", parts[0]]
        if parts[0] not in SERVED_DIRS or any(p in ("..", ".") or "\\" in p for p in parts):
            return None
        path = (self._static / Path(*parts)).resolve()
        ok = path.is_file() and path.suffix in CONTENT_TYPES and self._static in path.parents
        return path if ok else None

    def close(self) -> None:
        with self._changed:
            self._closing = True
            self._changed.notify_all()
        if self._thread.is_alive():
            self._httpd.shutdown()
        self._httpd.server_close()

    def __enter__(self) -> ScreenServer:
        return self.start()

    def __exit__(self, *exc: object) -> None:
        self.close()


class _Server(ThreadingHTTPServer):
    daemon_threads = True
    allow_reuse_address = False  # a second app on the same port must fail, not share it


def _handler_for(screen: ScreenServer) -> type[BaseHTTPRequestHandler]:
    class Handler(BaseHTTPRequestHandler):
        server_version = "DressingScreen/1"

        def log_message(self, format: str, *args: object) -> None:  # noqa: A002 - the base's name
            pass  # the page polls nothing and reconnects quietly: no log line per request

        def do_GET(self) -> None:  # noqa: N802 - http.server's name
            path = urlsplit(self.path).path
            if path == "/state":
                self._send(HTTPStatus.OK, json.dumps(screen.state.to_json()).encode(), ".json")
            elif path == "/events":
                self._events()
            elif (file := screen.file(path)) is not None:
                self._send(HTTPStatus.OK, file.read_bytes(), file.suffix)
            else:
                self._send(
                    HTTPStatus.NOT_FOUND, b"not found: this server serves the person's screen at /", ".txt"
                )

        def do_POST(self) -> None:  # noqa: N802
            self._send(HTTPStatus.METHOD_NOT_ALLOWED, b"the screen page is read-only", ".txt")

        do_PUT = do_DELETE = do_PATCH = do_POST  # noqa: N815

        def _send(self, status: HTTPStatus, body: bytes, suffix: str) -> None:
            self.send_response(status)
            self.send_header("Content-Type", CONTENT_TYPES[suffix])
            self.send_header("Content-Length", str(len(body)))
            self.send_header("Cache-Control", "no-cache")
            self.end_headers()
            self.wfile.write(body)

        def _events(self) -> None:
            self.send_response(HTTPStatus.OK)
            self.send_header("Content-Type", "text/event-stream")
            self.send_header("Cache-Control", "no-cache")
            self.end_headers()
            state = screen.state
            try:
                self.wfile.write(b"retry: 1000\n\n" + _event(state))
                self.wfile.flush()
                while True:
                    newer = screen.wait_newer(state.seq, KEEPALIVE_S)
                    if newer is None:
                        if screen.wait_newer(state.seq, 0) is None and screen._closing:
                            return
                        self.wfile.write(b": keepalive\n\n")
                    else:
                        state = newer
                        self.wfile.write(_event(state))
                    self.wfile.flush()
            except (BrokenPipeError, ConnectionResetError):
                return  # the page went away; it reconnects when it comes back

    return Handler


def _event(state: ScreenState) -> bytes:
    return f"id: {state.seq}\ndata: {json.dumps(state.to_json())}\n\n".encode()
