"""The person's screen page of the running app (``python -m app run``, served beside viser) in
Debian's Chromium: it shows the text of the request event the episode recorded."""

from __future__ import annotations

import re
import time

import pytest
from sqlmodel import Session

from app.bench.chromium import free_port
from app.engine import events as ev
from app.snapshot import stored_events
from app.storage import episodes as ep_store
from app.storage.db import create_engine_for

pytestmark = pytest.mark.slow
LONG_S = 600.0  # [s] the first request comes after the planner and feasible sets, slow under load

_RECORD_SHOWN = """() => {
  const el = document.getElementById('text');
  window.__shown = [el.textContent];
  new MutationObserver(() => window.__shown.push(el.textContent))
    .observe(el, {childList: true, characterData: true, subtree: true});
}"""


def _first_request(db: str, app, timeout_s: float) -> ev.RequestShown:
    """The first request event stored in the app's database (events are committed within 0.5 s)."""
    engine = create_engine_for(db)
    end = time.monotonic() + timeout_s
    try:
        while time.monotonic() < end:
            assert app.proc.poll() is None, f"the app exited early:\n{app.output}"
            try:
                with Session(engine) as s:
                    record = ep_store.load_episode(s, 1)
                found = [e for e in stored_events(record.events) if isinstance(e, ev.RequestShown)]
                if found:
                    return found[0]
            except Exception:  # noqa: BLE001 - the episode's row is not there yet
                pass
            time.sleep(1.0)
    finally:
        engine.dispose()
    raise AssertionError(f"no request recorded within {timeout_s:.0f} s:\n{app.output}")


def test_the_persons_screen_shows_the_request_events_text(browser_page, tmp_path, live_app, live_args):
    args = live_args
    db = args[args.index("--db") + 1]
    app = live_app("--port", str(free_port()), "--headless-seconds", str(LONG_S + 60), *args)
    try:
        app.url(timeout_s=120)  # printed after the screen's URL
        shown = re.search(r"Person's screen: (http://\S+)", app.output)
        assert shown is not None, app.output
        screen_url = shown.group(1)
        page = browser_page
        page.set_viewport_size({"width": 1024, "height": 600})
        page.goto(screen_url, timeout=120_000)
        page.evaluate(_RECORD_SHOWN)
        request = _first_request(db, app, LONG_S)
        assert request.text, "the request event carries the words shown"
        page.wait_for_function(
            "(t) => window.__shown.some(s => s.replace(/\\u00a0/g, ' ') === t)",
            arg=request.text,
            timeout=60_000,
        )
        page.screenshot(path=str(tmp_path / "person-screen.png"))
    finally:
        code = app.interrupt()
    assert code == 0, app.output
