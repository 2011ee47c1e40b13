"""``python -m app bench screen``: how soon a new prompt is on the person's screen page.

Serves the page (:class:`app.screen.ScreenServer`), opens it in Debian's
Chromium (Playwright over the DevTools protocol, the browser in its own
process group), publishes ``--prompts`` prompts one after another and reads,
for each, the time at which the page had drawn it (``Date.now()`` in the page,
the same machine clock as the publisher's). Prints
``prompt_to_page_ms`` (median, p95, max) and the count; the target is 100 ms.
"""

from __future__ import annotations

import json
import os
import signal
import socket
import subprocess
import tempfile
import time
from pathlib import Path

import numpy as np

from app.errors import DressingError, InvalidInputError
from app.requests import ACTIONS
from app.screen import ScreenServer, ScreenState

CHROMIUM = Path("/usr/bin/chromium")
CHROMIUM_ARGS = (
    "--headless",
    "--no-sandbox",
    "--disable-gpu",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    "--no-first-run",
)


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def measure(prompts: int = 40) -> dict:
    if not CHROMIUM.exists():
        raise DressingError("bench screen needs Debian's Chromium: apt-get install -y chromium")
    from playwright.sync_api import sync_playwright

    port = _free_port()
    with tempfile.TemporaryDirectory() as profile:
        proc = subprocess.Popen(
            [str(CHROMIUM), *CHROMIUM_ARGS, f"--remote-debugging-port={port}", f"--user-data-dir={profile}"],
            stdout=subprocess.DEVNULL,
            stderr=subprocess.DEVNULL,
            start_new_session=True,
        )
        try:
            return _run(sync_playwright, port, prompts)
        finally:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait()


def _run(sync_playwright, port: int, prompts: int) -> dict:
    latencies = []
    with ScreenServer(port=0) as srv, sync_playwright() as p:
        end = time.monotonic() + 120  # a loaded machine starts Chromium slowly
        while True:
            try:
                browser = p.chromium.connect_over_cdp(f"http://127.0.0.1:{port}", timeout=120_000)
                break
            except Exception:
                if time.monotonic() > end:
                    raise
                time.sleep(0.3)
        page = browser.contexts[0].new_page()
        page.goto(srv.url)
        page.wait_for_function("document.body.dataset.seq == '0'")
        for i in range(prompts):
            action = ACTIONS[i % len(ACTIONS)]
            t0 = time.time()
            s = srv.publish(ScreenState(text=f"Please move {5 * (i + 1)} cm ({action})", action=action))
            page.wait_for_function(f"document.body.dataset.seq == '{s.seq}'")
            latencies.append(int(page.evaluate("document.body.dataset.shownAt")) / 1000.0 - t0)
            time.sleep(0.05)  # prompts come seconds apart in an episode; do not queue them
        browser.close()
    ms = np.array(latencies) * 1000.0
    return {
        "prompts": prompts,
        "prompt_to_page_ms": {
            "median": round(float(np.median(ms)), 1),
            "p95": round(float(np.percentile(ms, 95)), 1),
            "max": round(float(ms.max()), 1),
        },
        "target_ms": 100,
    }


def main(args) -> int:
    if args.prompts < 1:
        raise InvalidInputError(f"--prompts must be >= 1; got {args.prompts}")
    result = measure(args.prompts)
    if args.json:
        print(json.dumps(result))
    else:
        m = result["prompt_to_page_ms"]
        print(
            f"prompt -> page: median {m['median']} ms, p95 {m['p95']} ms, max {m['max']} ms "
            f"({args.prompts} prompts)"
        )
    return 0
