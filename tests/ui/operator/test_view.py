"""The operator view's draw rate: slower while a browser that just connected loads the scene."""

from __future__ import annotations

from types import SimpleNamespace

import pytest

from app.ui.operator import view as view_module
from app.ui.operator.view import LOADING_HZ, LOADING_S, OperatorView

DRAW_HZ = 15.0


def test_the_scene_is_drawn_at_the_loading_rate_for_loading_s_after_a_browser_connects(monkeypatch):
    now = [100.0]
    monkeypatch.setattr(view_module.time, "monotonic", lambda: now[0])
    v = OperatorView(SimpleNamespace(scene=None), scene=None, baxter=None)
    assert v.period(DRAW_HZ) == pytest.approx(1 / DRAW_HZ), "no browser loading: the full rate"
    v.add_client(SimpleNamespace(client_id=7), panel=None, seen=0)
    assert v.period(DRAW_HZ) == pytest.approx(1 / LOADING_HZ)
    now[0] += LOADING_S - 0.1
    assert v.period(DRAW_HZ) == pytest.approx(1 / LOADING_HZ), "still loading"
    now[0] += 0.2
    assert v.period(DRAW_HZ) == pytest.approx(1 / DRAW_HZ), "loaded: the full rate again"
    v.remove_client(7)
    assert v.period(DRAW_HZ) == pytest.approx(1 / DRAW_HZ)
