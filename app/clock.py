"""Clocks: one time source for the episode engine and the simulated user.

The same code runs on a :class:`SimulatedClock` (time advances only when told,
so a batch run goes as fast as the machine can) or on a :class:`WallClock`
(real time, for the UI and a live tracker). Times are seconds [s] since the
clock's own epoch; only differences between them mean anything.
"""

from __future__ import annotations

import math
import threading
import time
from typing import Protocol, runtime_checkable

from app.errors import InvalidInputError


@runtime_checkable
class Clock(Protocol):
    """A source of time [s] that can also wait."""

    def now(self) -> float:
        """Current time [s]."""
        ...

    def sleep_until(self, t: float) -> None:
        """Return once ``now() >= t``; returns at once if ``t`` is already past."""
        ...


def _check_time(t: float, what: str) -> float:
    t = float(t)
    if not math.isfinite(t):
        raise InvalidInputError(f"{what} must be a finite time in seconds; got {t!r}")
    return t


class SimulatedClock:
    """Time that advances only when told: ``advance_to``, ``advance``, ``sleep_until``.

    ``sleep_until(t)`` jumps to ``t`` at once (nobody else needs to run in
    between in a single-threaded batch run). Thread-safe; time never goes back.
    """

    def __init__(self, start: float = 0.0) -> None:
        self._t = _check_time(start, "clock start")
        self._lock = threading.Lock()

    def now(self) -> float:
        return self._t

    def advance_to(self, t: float) -> float:
        """Move time forwards to ``t`` [s]; an earlier ``t`` is an error. Returns now()."""
        t = _check_time(t, "clock time")
        with self._lock:
            if t < self._t:
                raise InvalidInputError(
                    f"simulated time cannot go back: now {self._t:.6f} s, asked {t:.6f} s"
                )
            self._t = t
            return self._t

    def advance(self, dt: float) -> float:
        """Move time forwards by ``dt`` >= 0 [s]. Returns now()."""
        dt = _check_time(dt, "clock step")
        if dt < 0:
            raise InvalidInputError(f"clock step must be >= 0 s; got {dt!r}")
        with self._lock:
            self._t += dt
            return self._t

    def sleep_until(self, t: float) -> None:
        t = _check_time(t, "wake-up time")
        with self._lock:
            if t > self._t:
                self._t = t

    def __repr__(self) -> str:
        return f"SimulatedClock(now={self._t:.3f})"


class WallClock:
    """Real time from ``time.monotonic``, shifted so that ``now()`` starts at ``start``."""

    def __init__(self, start: float = 0.0) -> None:
        self._offset = _check_time(start, "clock start") - time.monotonic()

    def now(self) -> float:
        return time.monotonic() + self._offset

    def sleep_until(self, t: float) -> None:
        t = _check_time(t, "wake-up time")
        while True:  # time.sleep may wake early; loop until really due
            remaining = t - self.now()
            if remaining <= 0:
                return
            time.sleep(remaining)

    def __repr__(self) -> str:
        return f"WallClock(now={self.now():.3f})"
