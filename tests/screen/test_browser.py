"""The person's screen page in a real browser (Debian's Chromium): each prompt appears, large and whole."""

from __future__ import annotations

import os

import pytest

from app.screen import ScreenServer, ScreenState

FORWARDS_1_OF_2 = ScreenState(text="Please move 30 cm towards me", action="forwards", step=1, steps=2)
TURN_2_OF_2 = ScreenState(text="Please turn 20 degrees to your left", action="turn_left", step=2, steps=2)

pytestmark = pytest.mark.slow
ARTIFACTS = os.environ.get("DRESSING_TEST_ARTIFACTS")  # a folder for screenshots, when set


def _shown(page, seq: int) -> None:
    page.wait_for_function(f"document.body.dataset.seq == '{seq}'", timeout=30_000)


def test_the_page_shows_each_prompt_with_its_icon_and_step(browser_page, tmp_path):
    page = browser_page
    page.set_viewport_size({"width": 1280, "height": 800})
    with ScreenServer(port=0) as srv:
        srv.publish(FORWARDS_1_OF_2)
        page.goto(srv.url)
        _shown(page, 1)
        page.evaluate("document.fonts.ready")
        assert page.inner_text("#text") == "Please move 30\u00a0cm towards me"
        assert page.inner_text("#step") == "Step 1 of 2"
        assert page.locator("#icon svg polygon").count() >= 1
        # Readable from 2 m: letters at least ~10 % of the window's height, all of them inside it.
        size = page.evaluate("parseFloat(getComputedStyle(document.getElementById('text')).fontSize)")
        assert size >= 80
        box = page.evaluate("document.getElementById('text').getBoundingClientRect().toJSON()")
        assert box["top"] >= 0 and box["bottom"] <= 800 and box["right"] <= 1280
        if ARTIFACTS:
            page.screenshot(path=os.path.join(ARTIFACTS, "screen_page_step1.png"))

        srv.publish(TURN_2_OF_2)
        _shown(page, 2)
        assert page.inner_text("#step") == "Step 2 of 2"
        assert page.get_attribute("#icon svg", "aria-label") == "turn_left"

        srv.publish(ScreenState(text="Thank you. Please stay still while I move."))
        _shown(page, 3)
        assert page.inner_text("#step") == ""
        assert not page.locator("#icon svg").count()  # no arrow for a plain message


def test_a_long_message_still_fits_the_window(browser_page):
    page = browser_page
    page.set_viewport_size({"width": 1024, "height": 600})
    with ScreenServer(port=0) as srv:
        srv.publish(ScreenState(text="Please move your left arm " * 12))
        page.goto(srv.url)
        _shown(page, 1)
        page.evaluate("document.fonts.ready")
        box = page.evaluate("document.getElementById('text').getBoundingClientRect().toJSON()")
        assert box["bottom"] <= 600 and box["top"] >= 0


def test_letters_are_fitted_again_when_the_icon_arrives_after_the_prompt(browser_page):
    """The arrow icons may load after the first prompt (a busy host): the icon then takes its
    share of the width and the words must be fitted again, not left overflowing the window."""
    page = browser_page
    page.set_viewport_size({"width": 1280, "height": 800})
    release = []

    def late_icons(route):
        release.append(route)

    page.route("**/icons/arrows.json", late_icons)
    with ScreenServer(port=0) as srv:
        srv.publish(FORWARDS_1_OF_2)
        page.goto(srv.url)
        _shown(page, 1)
        page.evaluate("document.fonts.ready")
        assert not page.locator("#icon svg").count()  # words alone, fitted to the whole width
        release[0].continue_()
        page.wait_for_function("document.querySelectorAll('#icon svg polygon').length > 0")
        box = page.evaluate("document.getElementById('text').getBoundingClientRect().toJSON()")
        assert box["top"] >= 0 and box["bottom"] <= 800 and box["right"] <= 1280
