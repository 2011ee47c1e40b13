"""The episode browser and replay in Debian's Chromium: list, open, scrub to a request.

``python -m app replay`` runs as a subprocess on a database holding two real
episodes; the browser opens the list, opens one episode, jumps to its first
request and sees that request's text on Baxter's screen and Algorithm 1's
line 8 highlighted. A second browser opens the other episode at another time:
each keeps its own timeline.
"""

from __future__ import annotations

import subprocess
import sys
import threading
import time

import pytest
from sqlmodel import Session

from app.storage import create_engine_for, init_db
from app.storage.episodes import read_events
from tests._episodes import store_trial
from tests.test_ui_browser import CHROMIUM, ROOT, _connect, _end_group, _free_port

pytestmark = [
    pytest.mark.slow,
    pytest.mark.skipif(not CHROMIUM.exists(), reason="Debian's chromium is not installed"),
]


class _Replay:
    def __init__(self, db: str, port: int):
        self.proc = subprocess.Popen(
            [
                sys.executable,
                "-m",
                "app",
                "replay",
                "--db",
                db,
                "--port",
                str(port),
                "--headless-seconds",
                "500",
            ],
            cwd=ROOT,
            stdout=subprocess.PIPE,
            stderr=subprocess.STDOUT,
            text=True,
            start_new_session=True,
        )
        self.lines: list[str] = []
        threading.Thread(target=lambda: self.lines.extend(self.proc.stdout), daemon=True).start()

    def url(self, timeout_s: float) -> str:
        end = time.monotonic() + timeout_s
        while time.monotonic() < end:
            for line in self.lines:
                if "replay: http://" in line:
                    return line.split("replay: ")[1].split()[0]
            assert self.proc.poll() is None, "".join(self.lines)
            time.sleep(0.2)
        raise AssertionError("no URL printed:\n" + "".join(self.lines))


def _text(page) -> str:
    return page.evaluate("document.body.innerText")


def _choose(page, which: str, containing: str) -> None:
    """Pick the option ``containing`` in a viser dropdown (a combobox): the episode list or the event list.

    Clicks are forced (software GL keeps the page busy drawing) and retried until the box shows it.
    """
    for _ in range(10):
        boxes = page.locator("input[aria-haspopup=listbox]")
        box = (
            boxes.last
            if which == "events"
            else page.locator("input[aria-haspopup=listbox][value^='#']").first
        )
        if containing in box.input_value(timeout=60_000):
            return
        box.click(timeout=120_000, force=True)
        option = page.get_by_role("option").filter(has_text=containing).first
        option.wait_for(state="visible", timeout=120_000)
        time.sleep(1.0)  # the list opens with an animation
        option.click(timeout=120_000, force=True)
        time.sleep(1.0)
    raise AssertionError(f"could not pick {containing!r} in the {which} list")


def test_open_an_episode_and_scrub_to_a_request(chromium, tmp_path):
    sync_api = pytest.importorskip("playwright.sync_api")
    db = f"sqlite:///{tmp_path / 'episodes.sqlite'}"
    engine = create_engine_for(db)
    init_db(engine)
    first = store_trial(engine, user="ann")
    second = store_trial(engine, user="bob", learn=False)
    with Session(engine) as s:
        request = next(e for e in read_events(s, first) if e.kind == "request_shown")
    app = _Replay(db, _free_port())
    try:
        url = app.url(timeout_s=90)
        with sync_api.sync_playwright() as p:
            browser = _connect(p, chromium)
            ctx = browser.new_context()
            page = ctx.new_page()
            page.set_viewport_size({"width": 1100, "height": 720})
            page.goto(url, timeout=90_000)
            page.wait_for_function(
                "document.body.innerText.includes('ann') && document.body.innerText.includes('bob')",
                timeout=180_000,
            )
            listed = _text(page)
            _choose(page, "episodes", "· ann ·")
            page.get_by_role("button", name="Open episode").click(timeout=120_000, force=True)
            page.wait_for_function(f"document.body.innerText.includes('episode {first}')", timeout=120_000)
            _choose(page, "events", "request: ")  # the first request in the event list
            page.wait_for_function(
                f"document.body.innerText.includes({request.payload['text']!r})", timeout=120_000
            )
            page.wait_for_function("document.querySelector('.current-line') !== null", timeout=60_000)
            line = page.evaluate("document.querySelector('.current-line').dataset.line")
            shown = _text(page)
            time.sleep(5)  # the robot's meshes arrive
            page.screenshot(path=str(tmp_path / "replay.png"), timeout=120_000)
            # A second browser replays the other episode: the first keeps its own time.
            other = ctx.new_page()
            other.set_viewport_size({"width": 900, "height": 600})
            other.goto(url, timeout=90_000)
            other.wait_for_function("document.body.innerText.includes('bob')", timeout=180_000)
            _choose(other, "episodes", "· bob ·")
            other.get_by_role("button", name="Open episode").click(timeout=120_000, force=True)
            other.wait_for_function(f"document.body.innerText.includes('episode {second}')", timeout=120_000)
            other.get_by_role("button", name="event ▶").click(timeout=120_000, force=True)
            time.sleep(2)
            still = _text(page)
            browser.close()
    finally:
        _end_group(app.proc)
    assert "no episodes match" not in listed and "Open episode" in listed
    assert f'Screen: "{request.payload["text"]}"' in shown
    assert line == request.payload["line"] == "A1.8"
    assert f"**{request.t:.1f} s**".strip("*") in shown  # the timeline stands at the request
    assert f"{request.t:.1f} s" in still and f"episode {first}" in still  # untouched by the other browser
    assert "Traceback" not in "".join(app.lines), "".join(app.lines)
