"""The episode browser and replay as a page of the logged-in app, in Debian's Chromium.

``python -m app run`` (the main app, behind its login) runs on a database holding two real
episodes and two accounts. A therapist logs in, opens "Episodes and replay" from the page
chooser, opens ann's episode, jumps to its first request and sees that request's text on
Baxter's screen and Algorithm 1's line 8 highlighted. An operator in a second browser opens
bob's episode and steps to an event: the first browser keeps its own timeline.
"""

from __future__ import annotations

import time

import pytest
from sqlmodel import Session

from app.loopback import free_port
from app.storage import create_engine_for, init_db
from app.storage.accounts import create_account
from app.storage.episodes import read_events
from app.ui.replay.in_app import TITLE

pytestmark = pytest.mark.slow
LONG = 180_000  # [ms] software GL on a loaded 2-core machine is slow


def _text(page) -> str:
    return page.evaluate("document.body.innerText")


def _wait_text(page, text: str, timeout: int = LONG) -> None:
    page.wait_for_function(f"document.body.innerText.includes({text!r})", timeout=timeout)


def _field(page, label: str):
    """viser's input next to a label (its labels are not tied to their inputs)."""
    xpath = (
        f"xpath=//label[normalize-space()='{label}']/ancestor::div[contains(@class,'mantine-Flex-root')][1]"
        "//*[self::input or self::textarea]"
    )
    return page.locator(xpath).first


def _login_to_replay(page, url: str, user: str, password: str) -> None:
    page.goto(url, timeout=LONG)
    _wait_text(page, "log in")
    assert "Open episode" not in _text(page)  # no episode browser before the login
    _field(page, "Username").fill(user, timeout=LONG)
    _field(page, "Password").fill(password, timeout=LONG)
    page.get_by_role("button", name="Log in").click(timeout=LONG, force=True)
    _wait_text(page, "Logged in as")
    _choose(page, _field(page, "Page"), TITLE)
    _wait_text(page, "Open episode")
    _wait_text(page, "ann")  # the list, filled after the page's widgets
    _wait_text(page, "bob")


def _choose(page, box, containing: str) -> None:
    """Pick the option ``containing`` in a viser dropdown; clicks forced and retried (software GL)."""
    for _ in range(10):
        if containing in box.input_value(timeout=60_000):
            return
        box.click(timeout=LONG, force=True)
        option = page.get_by_role("option").filter(has_text=containing).first
        option.wait_for(state="visible", timeout=LONG)
        time.sleep(0.5)  # the list opens with an animation
        option.click(timeout=LONG, force=True)
        time.sleep(0.5)
    raise AssertionError(f"could not pick {containing!r}")


def _open(page, user: str, episode: int) -> None:
    _choose(page, _field(page, "Episode"), f"· {user} ·")
    page.get_by_role("button", name="Open episode").click(timeout=LONG, force=True)
    _wait_text(page, f"episode {episode}")


def test_log_in_open_an_episode_and_seek_to_a_request(
    browser_page, tmp_path, store_trial, live_app, live_args
):
    args = live_args
    db = args[args.index("--db") + 1]
    engine = create_engine_for(db)
    init_db(engine)
    first = store_trial(engine, user="ann")
    second = store_trial(engine, user="bob", learn=False)
    with Session(engine) as s:
        create_account(s, "dr_lee", "good-password", "therapist")
        create_account(s, "op", "operator-pass", "operator")
        request = next(e for e in read_events(s, first) if e.kind == "request_shown")
    engine.dispose()
    app = live_app("--port", str(free_port()), "--headless-seconds", "600", *args)
    try:
        url = app.url(timeout_s=120)
        page = browser_page
        page.set_viewport_size({"width": 1100, "height": 700})
        _login_to_replay(page, url, "dr_lee", "good-password")
        listed = _text(page)
        _open(page, "ann", first)
        _choose(page, _field(page, "Jump to event"), "request: ")  # the first request in the event list
        _wait_text(page, f'Screen: "{request.payload["text"]}"')
        page.wait_for_function("document.querySelector('.current-line') !== null", timeout=60_000)
        line = page.evaluate("document.querySelector('.current-line').dataset.line")
        shown = _text(page)
        time.sleep(4)  # the robot's meshes arrive
        page.screenshot(path=str(tmp_path / "replay.png"), timeout=LONG)
        # An operator replays the other episode in a second browser: the first keeps its own time.
        page.set_viewport_size({"width": 640, "height": 420})  # software GL: the first draws less meanwhile
        other = page.context.new_page()
        other.set_viewport_size({"width": 640, "height": 420})  # software GL: fewer pixels, sooner
        _login_to_replay(other, url, "op", "operator-pass")
        _open(other, "bob", second)
        other.get_by_role("button", name="event ▶").click(timeout=LONG, force=True)
        time.sleep(1.5)
        still = _text(page)
        other.close()
    finally:
        rc = app.interrupt()
    assert "no episodes match" not in listed and "ann" in listed and "bob" in listed
    assert line == request.payload["line"] == "A1.8"
    assert f"{request.t:.1f} s of" in shown  # the timeline stands at the request
    assert f"{request.t:.1f} s of" in still and f"episode {first}" in still  # untouched by the other
    assert rc == 0
    app.assert_clean()
