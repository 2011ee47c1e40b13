"""The real app in a real browser: ``python -m app run`` opened in Debian's Chromium.

Chromium runs in its own process group (Playwright attaches over CDP), so the
whole group can be ended after the test and no orphan keeps reconnecting.
"""

from __future__ import annotations

import os
import re
import signal
import socket
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[1]
CHROMIUM = Path("/usr/bin/chromium")
CHROMIUM_ARGS = [
    "--headless",
    "--no-sandbox",
    "--disable-gpu",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    "--no-first-run",
]
URL_LINE = re.compile(r"Dressing assistant: (http://\S+)")

pytestmark = [
    pytest.mark.slow,
    pytest.mark.skipif(
        not CHROMIUM.exists(), reason="Debian's chromium is not installed (apt-get install -y chromium)"
    ),
]


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


class _App:
    """``python -m app run`` as a subprocess in its own session, its output collected."""

    def __init__(self, *args: str):
        self.proc = subprocess.Popen(
            [sys.executable, "-m", "app", "run", *args],
            cwd=ROOT,
            stdout=subprocess.PIPE,
            stderr=subprocess.STDOUT,
            text=True,
            start_new_session=True,
            preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL),  # as from a terminal
        )
        self.lines: list[str] = []
        threading.Thread(target=self._read, daemon=True).start()

    def _read(self) -> None:
        assert self.proc.stdout is not None
        for line in self.proc.stdout:
            self.lines.append(line)

    @property
    def output(self) -> str:
        return "".join(self.lines)

    def url(self, timeout_s: float) -> str:
        end = time.monotonic() + timeout_s
        while time.monotonic() < end:
            m = URL_LINE.search(self.output)
            if m:
                return m.group(1)
            assert self.proc.poll() is None, f"the app exited early:\n{self.output}"
            time.sleep(0.1)
        raise AssertionError(f"the app printed no URL in {timeout_s} s:\n{self.output}")

    def interrupt(self, timeout_s: float = 30.0) -> int:
        """Ctrl-C (SIGINT to the whole group, as a terminal sends it); returns the exit code."""
        if self.proc.poll() is None:
            os.killpg(self.proc.pid, signal.SIGINT)
        try:
            return self.proc.wait(timeout=timeout_s)
        finally:
            _end_group(self.proc)

    def wait(self, timeout_s: float) -> int:
        try:
            return self.proc.wait(timeout=timeout_s)
        finally:
            _end_group(self.proc)


def _end_group(proc: subprocess.Popen) -> None:
    for sig in (signal.SIGTERM, signal.SIGKILL):
        try:
            os.killpg(proc.pid, sig)
        except ProcessLookupError:
            return
        time.sleep(0.3)


def _assert_clean(output: str) -> None:
    for bad in ("Traceback", "leaked", "Error:"):
        assert bad not in output, f"{bad!r} in the app's output:\n{output}"


@pytest.fixture
def chromium(tmp_path):
    """Debian's Chromium with a DevTools port, in its own process group; ended after the test."""
    port = _free_port()
    proc = subprocess.Popen(
        [
            str(CHROMIUM),
            *CHROMIUM_ARGS,
            f"--remote-debugging-port={port}",
            f"--user-data-dir={tmp_path / 'profile'}",
        ],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
        start_new_session=True,
    )
    try:
        yield f"http://127.0.0.1:{port}"
    finally:
        _end_group(proc)


def _connect(playwright, cdp_url: str, timeout_s: float = 30.0):
    end = time.monotonic() + timeout_s
    while True:
        try:
            return playwright.chromium.connect_over_cdp(cdp_url)
        except Exception:
            if time.monotonic() > end:
                raise
            time.sleep(0.3)


def _live_args(tmp_path) -> list[str]:
    """A fresh database and the coarse feasible sets of the test cache (built once, shared)."""
    from _sim import sim_world

    sim_world()  # DRESSING_CACHE_DIR -> a temp dir the subprocess inherits
    return ["--coarse", "--db", f"sqlite:///{tmp_path / 'live.sqlite'}"]


def _scene_drawn(shot) -> bool:
    """The 3D view (left of the panel, below the toast) shows more than an empty floor."""
    import cv2

    img = cv2.imread(str(shot))
    if img is None or img.shape[0] <= 100:
        return False
    scene = img[img.shape[0] // 3 :, : int(img.shape[1] * 0.58)]  # the panel starts at ~60 %
    return bool(scene.std() > 10 and len(np.unique(scene.reshape(-1, 3), axis=0)) > 50)


def test_the_live_page_shows_the_scene_and_the_panel_and_starts_episodes(chromium, tmp_path):
    sync_api = pytest.importorskip("playwright.sync_api")
    app = _App("--port", str(_free_port()), "--headless-seconds", "200", *_live_args(tmp_path))
    try:
        url = app.url(timeout_s=60)
        with sync_api.sync_playwright() as p:
            browser = _connect(p, chromium)
            page = browser.contexts[0].new_page() if browser.contexts else browser.new_page()
            page.set_viewport_size({"width": 1000, "height": 560})
            page.goto(url, timeout=60_000)
            page.wait_for_selector("canvas", timeout=90_000)
            # The first episode starts by itself and is recorded as episode 1 of the fresh database.
            page.wait_for_function(
                "document.body.innerText.includes('recorded as episode 1')", timeout=150_000
            )
            shot = tmp_path / "app.png"
            for _ in range(12):  # the robot's meshes (~5 MB) arrive and render in software GL: wait for them
                time.sleep(3.0)
                page.screenshot(path=str(shot), timeout=120_000)
                if _scene_drawn(shot):
                    break
            text = page.evaluate("document.body.innerText")
            n_canvas = page.locator("canvas").count()
            # A button's callback reaches the runner (through its queue): a new episode is recorded.
            page.get_by_role("button", name="Start episode").click(timeout=90_000)
            page.wait_for_function(
                "document.body.innerText.includes('recorded as episode 2')", timeout=90_000
            )
            browser.close()
    finally:
        code = app.interrupt()
    assert n_canvas >= 1
    assert "STOP ROBOT" in text and "Algorithm 1" in text and "Baxter's screen" in text and "phase" in text
    assert "Traceback" not in text and "Exception" not in text
    assert _scene_drawn(shot), "the 3D view looks blank"
    assert code == 0, app.output
    _assert_clean(app.output)


def test_a_bad_headless_duration_is_refused():
    app = _App("--headless-seconds", "-1")
    assert app.wait(timeout_s=30) == 2
    assert "--headless-seconds must be > 0" in app.output
