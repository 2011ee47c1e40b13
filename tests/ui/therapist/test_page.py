"""The therapist page in one browser through viser's own protocol (no Chromium): what it says
when the browser's session has ended meanwhile."""

from __future__ import annotations

import time

import pytest
from sqlmodel import Session

from app.auth.policy import Principal
from app.auth.service import AuthService
from app.storage import audit, create_user, memory_engine
from app.workspace.service import Workspace

viser = pytest.importorskip("viser")
from app.ui.therapist.page import TherapistPage  # noqa: E402
from app.ui.widgets.inputs import set_value  # noqa: E402

LEE = Principal("dr_lee", "therapist", "10.0.0.7:1")


def _press(button) -> None:
    for cb in list(button._impl.update_cb):  # what viser runs when the browser sends the click
        cb(None)


@pytest.fixture
def page(wire_browser):
    engine = memory_engine()
    with Session(engine) as s:
        create_user(s, "ann", 1.62, True)
    server = viser.ViserServer(host="127.0.0.1", port=0, verbose=False)
    wire_browser(server.get_port())
    end = time.monotonic() + 30.0
    while not server.get_clients():
        assert time.monotonic() < end, "the browser did not connect"
        time.sleep(0.02)
    (client,) = server.get_clients().values()
    who: dict[str, Principal | None] = {"now": LEE}
    p = TherapistPage(client, Workspace(engine, AuthService(engine)), lambda: who["now"])
    yield p, who, engine
    p.close()
    server.stop()


def test_a_limit_added_then_an_edit_after_the_session_ended_is_refused_and_said(page):
    p, who, engine = page
    assert p.user.value == "ann" and "No limits" in p.table.content
    set_value(p.add_reason, "wheelchair footrest")
    _press(p.add)
    assert "Added" in p.message.content and len(p.views) == 1
    (added,) = p.views
    who["now"] = None  # the session ended while the page was open
    set_value(p.bound, 80.0)
    set_value(p.reason, "measured again")
    _press(p.save)
    assert p.message.content.startswith("**Refused:** log in first")
    with Session(engine) as s:
        assert [e.who for e in audit.events(s, actions=["refused"])] == ["(not logged in)"]
    who["now"] = LEE
    p._reload()
    assert [v.constraint.version for v in p.views] == [added.constraint.version], "nothing changed"
    set_value(p.still_mm, 40.0)
    set_value(p.still_reason, "tremor")
    _press(p.still_save)
    assert "Stillness tolerance saved: **40 mm**" in p.message.content
    assert p.still_state.content.startswith("Now **40 mm**: ")
