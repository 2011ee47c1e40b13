"""Clocks: simulated time moves only when told; wall time moves by itself."""

from __future__ import annotations

import pytest

from app.clock import Clock, SimulatedClock, WallClock
from app.errors import InvalidInputError


def test_simulated_clock_moves_only_when_told():
    c = SimulatedClock(start=2.0)
    assert c.now() == 2.0
    assert c.now() == 2.0
    assert c.advance(0.5) == 2.5
    assert c.advance_to(4.0) == 4.0
    c.sleep_until(10.0)
    assert c.now() == 10.0
    c.sleep_until(3.0)  # already past: no change, no error
    assert c.now() == 10.0


def test_simulated_clock_never_goes_back():
    c = SimulatedClock()
    c.advance_to(1.0)
    with pytest.raises(InvalidInputError, match="cannot go back"):
        c.advance_to(0.5)
    with pytest.raises(InvalidInputError, match=">= 0"):
        c.advance(-0.1)
    with pytest.raises(InvalidInputError, match="finite"):
        c.advance_to(float("nan"))
    assert c.now() == 1.0


def test_wall_clock_is_monotonic_and_sleep_reaches_its_target():
    c = WallClock(start=100.0)
    t0 = c.now()
    assert t0 >= 100.0
    c.sleep_until(t0 + 0.01)
    assert c.now() >= t0 + 0.01
    c.sleep_until(t0 - 5.0)  # past: returns at once


def test_both_clocks_satisfy_the_protocol():
    assert isinstance(SimulatedClock(), Clock)
    assert isinstance(WallClock(), Clock)
