"""The real app in a real browser: ``python -m app run`` opened in Debian's Chromium.

Chromium runs in its own process group (Playwright attaches over CDP), so the
whole group can be ended after the test and no orphan keeps reconnecting.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from app.bench.chromium import CHROMIUM, MISSING
from app.bench.chromium import connect as _connect  # noqa: F401 - also used by the other browser tests
from app.loopback import free_port as _free_port

ROOT = Path(__file__).resolve().parents[2]

pytestmark = [
    pytest.mark.slow,
    pytest.mark.skipif(not CHROMIUM.exists(), reason=MISSING),
]


def _scene_drawn(shot) -> bool:
    """The 3D view (left of the panel, below the toast) shows more than an empty floor."""
    import cv2

    img = cv2.imread(str(shot))
    if img is None or img.shape[0] <= 100:
        return False
    scene = img[img.shape[0] // 3 :, : int(img.shape[1] * 0.58)]  # the panel starts at ~60 %
    return bool(scene.std() > 10 and len(np.unique(scene.reshape(-1, 3), axis=0)) > 50)


def _field(page, label: str):
    """A viser text field by its label (its input is not linked to the label)."""
    return page.locator(
        f"xpath=//label[normalize-space()='{label}']/ancestor::div[contains(@class,'mantine-Flex-root')][1]//input"
    ).first


def _pick(page, label: str, option: str) -> None:
    _field(page, label).click(force=True)
    page.get_by_role("option", name=option, exact=True).click(force=True)


_WHERE_JS = (
    "const t = document.body.innerText; const i = t.indexOf('phase ');"
    " const where = i < 0 ? '' : t.slice(i, t.indexOf('\\n', i));"
)


_STATE_JS = (
    " const e = document.querySelector('.current-line');"
    " return {where, line: e ? e.dataset.line || '' : '', done: t.includes('outcome:'),"
    " learned: t.includes('head.x >')};"
)


def _state(page) -> dict:
    """The status line ("phase select (step) · line A1.6"), the highlighted line, whether the
    episode ended and whether a learned limit is listed: one round trip to the page."""
    return page.evaluate(f"(() => {{ {_WHERE_JS} {_STATE_JS} }})()")


def _wait_moved(page, before: str, timeout_s: float) -> dict | None:
    """Wait in the page until the phase or line differs from ``before``: the new state (None:
    it did not move). Software GL keeps the page's main thread busy, so each round trip costs
    up to a second: the wait returns the state itself instead of asking again."""
    try:
        moved = page.wait_for_function(
            f"(prev) => {{ {_WHERE_JS} if (where === prev && !t.includes('outcome:')) return null;"
            f" {_STATE_JS} }}",
            arg=before,
            timeout=timeout_s * 1000,
        )
    except Exception:  # noqa: BLE001 - Playwright's TimeoutError: the person is still moving
        return None
    return moved.json_value()


def test_an_operator_creates_a_seated_user_and_steps_through_algorithm_1(
    chromium, tmp_path, live_app, live_args
):
    """Create a 1.62 m seated user, pick the hat and the wheelchair person, Step to the end;
    the highlight moves, the learned limit's plane appears; a second browser sees the same and
    cannot press Step until it takes control."""
    sync_api = pytest.importorskip("playwright.sync_api")
    # Seed 3 with the paper's policy asks the wheelchair user for a placement beyond the limit.
    app = live_app("--port", str(_free_port()), "--headless-seconds", "1500", "--seed", "3", *live_args)
    lines_seen: list[str] = []
    try:
        url = app.url(timeout_s=60)
        with sync_api.sync_playwright() as p:
            browser = _connect(p, chromium)
            # Half the pixels' density: software GL renders a quarter of the pixels (a busy host).
            ctx = browser.new_context(device_scale_factor=0.5)
            a = ctx.new_page()
            a.set_default_timeout(120_000)
            a.set_viewport_size({"width": 900, "height": 620})
            a.goto(url, timeout=60_000)
            a.get_by_role("button", name="Start episode").wait_for()
            a.wait_for_function("document.body.innerText.includes('recorded as episode 1')", timeout=150_000)
            a.screenshot(path=str(tmp_path / "1-console.png"))
            first = tmp_path / "1-console.png"
            # A new user: seated, 1.62 m.
            a.get_by_text("New user", exact=True).click(force=True)
            _field(a, "Name or code").fill("Ms Test")
            a.get_by_label("Height [m]").fill("1.62")
            a.get_by_label("Seated (wheelchair)").check(force=True)
            a.get_by_role("button", name="Create user").click(force=True)
            a.wait_for_function(
                "[...document.querySelectorAll('input')].some(e => e.value === 'Ms Test (1.62 m, seated)')"
            )
            _pick(a, "Simulated person", "short_wheelchair")
            _pick(a, "Task", "hat")
            _pick(a, "Policy", "paper")
            a.get_by_label("Start in step mode").check(force=True)
            a.get_by_role("button", name="Start episode").click(force=True)
            a.wait_for_function("document.body.innerText.includes('recorded as episode 2')")
            a.wait_for_function("document.body.innerText.includes('(step)')")
            learned_shot = None
            step = a.get_by_role("button", name="Step")
            state = _state(a)
            for _ in range(40):
                if state["done"]:
                    break
                if learned_shot is None and state["learned"]:
                    learned_shot = tmp_path / "2-limit-learned.png"
                    a.screenshot(path=str(learned_shot))
                lines_seen.append(state["line"])
                step.click(force=True)
                moved = _wait_moved(a, state["where"], 45)
                if moved is None:  # waiting for the person: ask once more
                    step.click(force=True)
                    moved = _wait_moved(a, state["where"], 45)
                state = moved or _state(a)
            text_a = a.evaluate("document.body.innerText")
            # A second browser: the same session, no control until it takes it.
            b = ctx.new_page()
            b.set_default_timeout(120_000)
            b.set_viewport_size({"width": 900, "height": 620})
            b.goto(url, timeout=60_000)
            b.wait_for_function("document.body.innerText.includes('recorded as episode 2')")
            b.wait_for_function("document.body.innerText.includes('Another console has control')")
            step_b = b.get_by_role("button", name="Step")
            disabled_before = step_b.is_disabled()
            b.get_by_role("button", name="Take control").click(force=True)
            b.wait_for_function("!document.body.innerText.includes('Another console has control')")
            a.wait_for_function("document.body.innerText.includes('Another console has control')")
            enabled_after = step_b.is_enabled()
            a_disabled = a.get_by_role("button", name="Step").is_disabled()
            b.screenshot(path=str(tmp_path / "3-second-browser.png"))
            browser.close()
    finally:
        code = app.interrupt()
    assert _scene_drawn(first), "the 3D view looks blank"
    assert "outcome:" in text_a, f"the episode did not end by stepping; lines seen: {lines_seen}"
    assert len(set(lines_seen)) >= 4, f"the highlight should move through the algorithms: {lines_seen}"
    assert {"A1.3", "A1.6", "A1.8", "A2.3", "A2.6"} <= set(lines_seen), lines_seen
    assert learned_shot is not None and "head.x >" in text_a, "the wheelchair limit was learned and shown"
    assert "user Ms Test" in text_a, "the episode ran for the new user"
    assert disabled_before and enabled_after and a_disabled, "control moved to the second browser"
    assert code == 0, app.output
    app.assert_clean()


def test_a_bad_headless_duration_is_refused(live_app):
    app = live_app("--headless-seconds", "-1")
    assert app.wait(timeout_s=30) == 2
    assert "--headless-seconds must be > 0" in app.output
