"""Did the person answer a request with a move the stop test cannot see? (Algorithm 1 line 8)

The engine takes a request as answered when vision reports the asked part
moving and then the user stopped. The paper's stop test (``app.vision.stop``:
epsilon 10 degrees or 4 cm within gamma 0.6 s) cannot see every answer: a
person turning 15 degrees in place over their shortest move (1.9 s) peaks at
about 15 degrees/s, 9 degrees per gamma, and the torso's centre barely moves;
the turn is never "moving". The engine then waited its response timeout,
asked again and judged: the repeat counted as one more request, and a person
who had already turned turned once more (measured on the jacket sleeve: one
request in three of the short person's episodes was such a repeat).

:class:`ResponseWatch` is the second witness. It keeps, for the request on
the screen, the asked part's value on the request's axis (x, y, z [m] or
yaw [rad]) where the person was when the request was shown, and every value
since. The request counts as answered once

- the part has moved, in the direction asked, by at least the expectation's
  tolerance on that axis (or half the amount asked, when that is less): a
  move that the tracker's noise alone never makes; and
- it has been steady for ``steady_s``: every value within ``steady_m`` /
  ``steady_rad`` of the latest one, with samples covering that window (a
  person still turning changes by several degrees per second).

A move smaller than that (a person held at a limit from the start) is left
to the timeout, the repeat and the check, as before.
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass

from app.body.parts import BodyState
from app.expectation import axis_tolerance
from app.geometry import wrap_angle
from app.requests import RepositioningRequest

STEADY_S = 1.0  # [s] steady this long (the engine's settle time before the arm starts)
STEADY_M = 0.02  # [m] within this of the latest value (the filtered tracker wanders by a few mm)
STEADY_RAD = math.radians(3.0)  # [rad] (a filtered torso's yaw wanders by about a degree)


@dataclass(frozen=True)
class ResponseSettings:
    steady_s: float = STEADY_S
    steady_m: float = STEADY_M
    steady_rad: float = STEADY_RAD


class ResponseWatch:
    """The asked part's track since a request was shown (see the module docstring)."""

    def __init__(
        self,
        request: RepositioningRequest,
        before: BodyState,
        settings: ResponseSettings = ResponseSettings(),
    ) -> None:
        self.request = request
        self.settings = settings
        self.start = before.value(request.part, request.axis)
        e = request.expectations
        need = 0.5 * request.amount
        self.need = min(axis_tolerance(e[0].tolerance, request.axis), need) if e else need
        """Least move [m or rad] along the direction asked that counts as an answer."""
        self._samples: deque[tuple[float, float]] = deque()

    def _delta(self, v: float, ref: float) -> float:
        d = v - ref
        return wrap_angle(d) if self.request.axis == "yaw" else d

    def moved(self, body: BodyState) -> float:
        """How far [m or rad] the part has moved along the direction asked since the request."""
        return self.request.sign * self._delta(body.value(self.request.part, self.request.axis), self.start)

    def feed(self, t: float, body: BodyState) -> None:
        """One tracked body at time t [s] (every tick while the engine awaits the answer)."""
        if self._samples and t <= self._samples[-1][0]:
            return
        self._samples.append((t, body.value(self.request.part, self.request.axis)))
        while len(self._samples) > 2 and self._samples[1][0] <= t - self.settings.steady_s:
            self._samples.popleft()  # keep one sample at or before the window's start

    def answered(self, t: float) -> bool:
        """Moved far enough in the direction asked, and steady for ``steady_s`` until t [s]."""
        if not self._samples or self._samples[0][0] > t - self.settings.steady_s + 1e-9:
            return False  # the window is not covered yet
        latest = self._samples[-1][1]
        if self.request.sign * self._delta(latest, self.start) < self.need:
            return False
        tol = self.settings.steady_rad if self.request.axis == "yaw" else self.settings.steady_m
        return all(abs(self._delta(v, latest)) <= tol for _, v in self._samples)
