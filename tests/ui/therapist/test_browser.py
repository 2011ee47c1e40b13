"""The therapist workspace in the real app (``python -m app run``) in Debian's Chromium: a
therapist logs in, edits a bound with a reason, the plane moves and the history shows it; an
operator cannot edit (refused, shown and audited); five wrong passwords lock the account."""

from __future__ import annotations

import re
import time

import numpy as np
import pytest
from sqlmodel import Session

from app.auth.policy import Principal
from app.auth.service import AuthService
from app.bench.chromium import connect
from app.loopback import free_port
from app.storage import audit, create_engine_for, create_user, init_db
from app.storage.accounts import create_account
from app.workspace.limits import PlainLimit
from app.workspace.service import Workspace

pytestmark = pytest.mark.slow
LONG = 180_000  # [ms] software GL on a loaded 2-core machine is slow


def _field(page, label: str):
    """viser's input next to a label (its labels are not tied to the input for screen readers)."""
    xpath = (
        f"xpath=//label[normalize-space()='{label}']/ancestor::div[contains(@class,'mantine-Flex-root')][1]"
        "//*[self::input or self::textarea]"
    )
    return page.locator(xpath).first


def _text(page) -> str:
    return page.evaluate("document.body.innerText")


def _wait_text(page, text: str, timeout: int = LONG) -> None:
    page.wait_for_function(f"document.body.innerText.includes({text!r})", timeout=timeout)


def _login(page, user: str, password: str) -> None:
    # viser's panel takes no pointer events while its websocket is down (its DisconnectedGate,
    # what once held the Log in button for minutes under load), and it reconnects only while
    # the page has the focus: give it the focus, so a dropped connection comes back at once.
    page.bring_to_front()
    _field(page, "Username").fill(user, timeout=LONG)
    _field(page, "Password").fill(password, timeout=LONG)
    page.get_by_role("button", name="Log in").click(timeout=LONG)


def _scene(page, path) -> np.ndarray:
    import cv2

    page.screenshot(path=str(path), timeout=LONG)
    img = cv2.imread(str(path))
    return img[:, : int(img.shape[1] * 0.6)].astype(int)  # the 3D view, left of the panel


def _handle_tip(page, path) -> tuple[int, int]:
    """Where the drag handle's arrow head is on the screen: its saturated red, right of the view's
    axes icon and left of the panel."""
    import cv2

    page.screenshot(path=str(path), timeout=LONG)
    img = cv2.imread(str(path))
    h, w = img.shape[:2]
    hsv = cv2.cvtColor(img, cv2.COLOR_BGR2HSV)
    red = (hsv[..., 1] > 180) & (hsv[..., 2] > 180) & ((hsv[..., 0] < 8) | (hsv[..., 0] > 165))
    red[int(h * 0.85) :, :] = False
    red[:, :100] = red[:, int(w * 0.62) :] = False
    ys, xs = np.nonzero(red)
    assert len(xs) > 30, "no drag handle in the 3D view"
    tip = xs > xs.max() - 14
    return int(np.median(xs[tip])), int(np.median(ys[tip]))


def _seed(db: str) -> str:
    engine = create_engine_for(db)
    init_db(engine)
    with Session(engine) as s:
        create_account(s, "dr_lee", "good-password", "therapist")
        create_account(s, "op", "operator-pass", "operator")
        create_account(s, "dr_kim", "kims-password", "therapist")
        create_user(s, "ann", 1.62, True, "wheelchair")
    ws = Workspace(engine, AuthService(engine))
    return ws.add_limit(
        Principal("dr_lee", "therapist"), "ann", PlainLimit("head", "forwards", 90), "chair"
    ).uid


def test_therapist_edits_operator_is_refused_and_wrong_passwords_lock(
    chromium, tmp_path, live_app, live_args, wire_browser
):
    sync_api = pytest.importorskip("playwright.sync_api")
    args = live_args
    db = args[args.index("--db") + 1]
    uid = _seed(db)
    app = live_app("--port", str(free_port()), "--headless-seconds", "900", *args)
    try:
        url = app.url(timeout_s=90)
        raw = wire_browser(int(url.rstrip("/").rsplit(":", 1)[1]))  # reaches the port, never logs in
        with sync_api.sync_playwright() as p:
            browser = connect(p, chromium)
            page = browser.new_context().new_page()
            page.set_viewport_size({"width": 1200, "height": 760})
            page.goto(url, timeout=LONG)
            _wait_text(page, "log in")
            assert "Start episode" not in _text(page)  # nothing but the login before logging in
            page.screenshot(path=str(tmp_path / "login.png"), timeout=LONG)

            # Five wrong passwords lock an account, even for the right password after.
            for i in range(5):
                _login(page, "dr_kim", f"wrong-password-{i}")
                if i < 4:
                    _wait_text(page, f"{4 - i} more wrong password")
            _wait_text(page, "is locked for")
            _login(page, "dr_kim", "kims-password")
            time.sleep(2.0)
            _wait_text(page, "is locked for")
            locked_text = _text(page)
            page.screenshot(path=str(tmp_path / "locked.png"), timeout=LONG)
            # A therapist logs in and sees ann's limit.
            _login(page, "dr_lee", "good-password")
            _wait_text(page, "Therapist workspace")
            _wait_text(page, "90.0 cm")
            time.sleep(3.0)
            before = _scene(page, tmp_path / "before.png")
            # drags the plane's handle: the number follows (nothing is stored yet)
            for attempt in range(3):  # a loaded machine may draw the handle after the screenshot
                x0, y0 = _handle_tip(page, tmp_path / "handle.png")
                page.mouse.move(x0, y0)
                page.mouse.down()
                for k in range(1, 11):
                    page.mouse.move(x0 + 6 * k, y0 + 2 * k)
                    time.sleep(0.2)
                page.mouse.up()
                try:
                    _wait_text(page, "Dragged to", timeout=30_000 if attempt < 2 else LONG)
                    break
                except sync_api.TimeoutError:
                    if attempt == 2:
                        raise
                    time.sleep(3.0)
            dragged = re.search(r"Dragged to ([0-9.]+) cm", _text(page))
            # edits the bound with a reason: the plane moves, the table and the history show it
            _field(page, "New bound").fill("120", timeout=LONG)
            _field(page, "Reason").fill("measured again at the clinic", timeout=LONG)
            page.get_by_role("button", name="Save bound").click(timeout=LONG)
            _wait_text(page, "Saved: head.x > 120.0 cm")
            time.sleep(3.0)
            after = _scene(page, tmp_path / "after.png")
            moved = np.abs(after - before).max(axis=2) > 40
            page.get_by_role("tab", name="History").click(timeout=LONG)
            _wait_text(page, "measured again at the clinic")
            history = _text(page)
            page.screenshot(path=str(tmp_path / "history.png"), timeout=LONG)
            page.get_by_role("button", name="Log out").click(timeout=LONG)
            _wait_text(page, "Logged out")

            # An operator logs in: the console, and the workspace read-only; an edit is refused.
            _login(page, "op", "operator-pass")
            _wait_text(page, "Start episode")
            time.sleep(2.0)  # the live scene, drawn for the operator's browser meanwhile
            with raw._lock:
                raw_got = list(raw.messages)
            page.locator(
                "xpath=//label[normalize-space()='Page']/ancestor::div[contains(@class,'mantine-Flex-root')][1]//input"
            ).first.click(timeout=LONG)
            page.get_by_role("option", name="Therapist workspace").click(timeout=LONG)
            _wait_text(page, "Read only")
            _wait_text(page, "120.0 cm")
            _field(page, "New bound").fill("80", timeout=LONG)
            _field(page, "Reason").fill("operator trying", timeout=LONG)
            page.get_by_role("button", name="Save bound").click(timeout=LONG)
            _wait_text(page, "Refused:")
            refused_text = _text(page)
            page.screenshot(path=str(tmp_path / "operator.png"), timeout=LONG)
            page.get_by_role("button", name="Log out").click(timeout=LONG)
            _wait_text(page, "Logged out")

            browser.close()
    finally:
        code = app.interrupt()
    assert dragged is not None and float(dragged.group(1)) > 92.0, (
        "dragging the handle did not move the bound"
    )
    assert moved.sum() > 500, "the limit plane did not move in the 3D view"
    assert "head.x > 0.900" in history and "head.x > 1.200" in history and "dr_lee" in history
    assert "op (operator) may not change a user's limits" in refused_text
    assert "Logged in as" not in locked_text
    live = ("/person", "/skeleton", "/robot", "/grid", "/clearance", "/floor")
    assert any(m["type"].startswith("Gui") for m in raw_got), "the raw client was connected (its login)"
    sent = sorted({m["name"] for m in raw_got if str(m.get("name", "")).startswith(live)})
    assert sent == [], "a client that never logged in was sent the live scene"
    engine = create_engine_for(db)
    with Session(engine) as s:
        events = [(e.action, e.who) for e in audit.events(s)]
        refused = audit.events(s, actions=["refused"])
    ws = Workspace(engine, AuthService(engine))
    now = ws.constraints(Principal("dr_lee", "therapist"), "ann")[0].constraint
    assert (
        now.uid == uid and now.bound == pytest.approx(1.2) and now.version == 2
    )  # the operator's edit never landed
    assert ("login", "dr_lee") in events and ("login", "op") in events and ("locked_out", "dr_kim") in events
    assert ("login", "dr_kim") not in events
    assert [e.action for e in audit.events(Session(engine), who="dr_kim")].count("login_failed") == 6
    assert refused and refused[-1].who == "op" and refused[-1].client.startswith("127.0.0.1:")
    assert code == 0, app.output
    app.assert_clean()
