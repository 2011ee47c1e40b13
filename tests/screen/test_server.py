"""The person's screen page server: static files, the state, pushed prompts, no way out of static/."""

from __future__ import annotations

import json
import socket
import threading
import urllib.error
import urllib.request

import pytest

from app.screen import ScreenServer, ScreenState
from app.screen.server import ScreenPageError

FORWARDS_1_OF_2 = ScreenState(text="Please move 30 cm towards me", action="forwards", step=1, steps=2)
TURN_2_OF_2 = ScreenState(text="Please turn 20 degrees to your left", action="turn_left", step=2, steps=2)


@pytest.fixture
def server():
    with ScreenServer(port=0) as srv:
        yield srv


def _get(url: str) -> tuple[int, str, bytes]:
    try:
        with urllib.request.urlopen(url, timeout=5) as r:
            return r.status, r.headers["Content-Type"], r.read()
    except urllib.error.HTTPError as e:
        return e.code, e.headers["Content-Type"], e.read()


def test_page_and_assets_are_served(server):
    status, ctype, body = _get(server.url)
    assert status == 200 and ctype.startswith("text/html") and b"screen.js" in body
    for path, kind in [("screen.js", "javascript"), ("screen.css", "css"), ("icons/arrows.json", "json")]:
        status, ctype, _ = _get(server.url + path)
        assert status == 200 and kind in ctype, path
    status, ctype, body = _get(server.url + "fonts/DejaVuSans-Bold.ttf")
    assert status == 200 and ctype == "font/ttf" and len(body) > 100_000


@pytest.mark.parametrize(
    "path", ["../pyproject.toml", "screen/../../README.md", "%2e%2e/app/cli.py", "nothing", "db/x"]
)
def test_nothing_outside_static_is_served(server, path):
    status, _, body = _get(server.url + path)
    assert status == 404 and b"[project]" not in body


def test_state_follows_publish_and_counts(server):
    assert json.loads(_get(server.url + "state")[2])["seq"] == 0
    s = server.publish(FORWARDS_1_OF_2)
    assert s.seq == 1
    got = json.loads(_get(server.url + "state")[2])
    assert got["text"] == "Please move 30 cm towards me" and got["step_words"] == "Step 1 of 2"
    assert server.publish(FORWARDS_1_OF_2).seq == 1


def test_events_push_each_new_prompt(server):
    host, port = server.url.split("//")[1].strip("/").split(":")
    received: list[dict] = []
    done = threading.Event()

    def listen() -> None:
        with socket.create_connection((host, int(port)), timeout=10) as sock:
            sock.sendall(b"GET /events HTTP/1.1\r\nHost: x\r\n\r\n")
            buf = b""
            while not received or received[-1]["seq"] < 2:
                buf += sock.recv(4096)
                while b"\n\n" in buf:
                    block, buf = buf.split(b"\n\n", 1)
                    for line in block.split(b"\n"):
                        if line.startswith(b"data: "):
                            received.append(json.loads(line[6:]))
        done.set()

    t = threading.Thread(target=listen, daemon=True)
    t.start()
    server.wait_newer(-1, 0)  # the current state is sent on connect
    while not received:
        done.wait(0.01)
    server.publish(FORWARDS_1_OF_2)
    server.publish(TURN_2_OF_2)
    assert done.wait(10)
    seqs = [r["seq"] for r in received]
    assert seqs[0] == 0 and seqs[-1] == 2 and seqs == sorted(set(seqs))  # the newest always arrives
    assert received[-1]["action"] == "turn_left"


def test_the_page_is_read_only(server):
    req = urllib.request.Request(server.url + "state", data=b"{}", method="POST")
    with pytest.raises(urllib.error.HTTPError) as e:
        urllib.request.urlopen(req, timeout=5)
    assert e.value.code == 405


def test_a_taken_port_is_an_error_that_says_what_to_do(server):
    port = int(server.url.rsplit(":", 1)[1].strip("/"))
    with pytest.raises(ScreenPageError, match=rf"127.0.0.1:{port}: the port is taken.*--screen-port"):
        ScreenServer(port=port)


def test_close_ends_open_event_streams():
    srv = ScreenServer(port=0).start()
    host, port = srv.url.split("//")[1].strip("/").split(":")
    sock = socket.create_connection((host, int(port)), timeout=10)
    sock.sendall(b"GET /events HTTP/1.1\r\nHost: x\r\n\r\n")
    got = b""
    while b"retry" not in got:  # the headers and the first event may come in separate packets
        chunk = sock.recv(4096)
        assert chunk, "the stream closed before its first event"
        got += chunk
    srv.close()
    sock.settimeout(15)
    while sock.recv(4096):  # the stream ends (EOF) instead of hanging
        pass
    sock.close()
