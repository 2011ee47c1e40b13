"""The tracker watchdog on a simulated clock."""

from __future__ import annotations

import pytest

from app.errors import InvalidInputError
from app.vision.watchdog import Watchdog


def test_lost_after_the_timeout_and_back_with_the_next_frame_each_reported_once():
    w = Watchdog(timeout_s=0.1)
    assert w.feed(0.00) == []
    assert w.tick(0.05) == [] and w.tick(0.10) == []
    assert w.tick(0.11) == ["tracker_lost"]
    assert w.tick(0.50) == [] and w.lost
    assert w.feed(0.52) == ["tracker_back"]
    assert w.feed(0.55) == [] and w.tick(0.60) == []
    assert w.tick(0.70) == ["tracker_lost"]


def test_no_frame_at_all_is_a_lost_tracker():
    w = Watchdog(0.1)
    assert w.tick(10.0) == []  # the first tick starts the clock
    assert w.tick(10.2) == ["tracker_lost"]
    assert w.feed(10.3) == ["tracker_back"]


def test_timeout_must_be_positive():
    with pytest.raises(InvalidInputError):
        Watchdog(0.0)
