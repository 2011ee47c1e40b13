"""``python -m app bench screen``: how soon a new prompt is on the person's screen page.

Serves the page (:class:`app.screen.ScreenServer`), opens it in Debian's
Chromium (Playwright over the DevTools protocol, the browser in its own
process group), publishes ``--prompts`` prompts one after another and reads,
for each, the time at which the page had drawn it (``Date.now()`` in the page,
the same machine clock as the publisher's). Prints
``prompt_to_page_ms`` (median, p95, max) and the count; the target is 100 ms.
"""

from __future__ import annotations

import argparse
import json
import time
from typing import Any

import numpy as np

from app.bench import chromium
from app.errors import DressingError, InvalidInputError
from app.requests import ACTIONS
from app.screen import ScreenServer, ScreenState


def measure(prompts: int = 40) -> dict[str, Any]:
    if not chromium.available():
        raise DressingError(f"bench screen: {chromium.MISSING}")
    with chromium.Chromium() as browser:
        return _run(browser.cdp_url, prompts)


def _run(cdp_url: str, prompts: int) -> dict[str, Any]:
    from playwright.sync_api import sync_playwright

    latencies = []
    with ScreenServer(port=0) as srv, sync_playwright() as p:
        browser = chromium.connect(p, cdp_url)
        page = browser.new_context().new_page()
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


def main(args: argparse.Namespace) -> int:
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
