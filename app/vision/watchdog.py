"""The tracker watchdog: "tracker_lost" when no valid frame came for ``timeout_s``.

Driven by the caller's clock (``tick(now)``, ``feed(now)``), so it runs the
same on the wall clock and on a simulated one. Before the first valid frame
the tracker counts as lost once ``timeout_s`` has passed since the first
tick; the first valid frame then reports "tracker_back".
"""

from __future__ import annotations

import math
from typing import Literal

from app.errors import InvalidInputError

TrackerEvent = Literal["tracker_lost", "tracker_back"]
TRACKER_LOST: TrackerEvent = "tracker_lost"
TRACKER_BACK: TrackerEvent = "tracker_back"


class Watchdog:
    """Reports the tracker lost and back, each change once."""

    def __init__(self, timeout_s: float = 0.1):
        if not (math.isfinite(timeout_s) and timeout_s > 0):
            raise InvalidInputError(f"watchdog timeout_s must be positive; got {timeout_s!r}")
        self.timeout_s = timeout_s
        self.last_valid: float | None = None
        self.started: float | None = None
        self.lost = False

    def feed(self, now: float) -> list[TrackerEvent]:
        """A valid frame arrived at ``now`` [s]."""
        if self.started is None:
            self.started = now
        self.last_valid = now if self.last_valid is None else max(self.last_valid, now)
        if self.lost:
            self.lost = False
            return [TRACKER_BACK]
        return []

    def tick(self, now: float) -> list[TrackerEvent]:
        """Time has reached ``now`` [s]: "tracker_lost" if the timeout has just passed."""
        if self.started is None:
            self.started = now
        since = self.last_valid if self.last_valid is not None else self.started
        if not self.lost and now - since > self.timeout_s:
            self.lost = True
            return [TRACKER_LOST]
        return []
