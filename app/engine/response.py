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

It is also the witness that the answer has *begun* (:meth:`ResponseWatch.begun`),
which the stop test's "moving, then stopped" needs before the engine judges a
stop short: the stop test sees the tracker's noise too. On the jacket sleeve
(``short_wheelchair_left``, seed 1910160579) a noise excursion of the torso
read as "moving" 4 s after "Please move 45 cm towards me", the stop 0.8 s
later was judged before the person (5.5 s reaction) had moved, and the paper's
rule learned ``torso.x > 1.443`` where the person sat: a limit they do not
have, and no placement left. The answer has begun when an asked part is
displaced, in the direction asked, by ``k_start`` of that part's measured
noise floor (``app.vision.stillness``: a still trunk's displacement from
where it was reaches ~1.5 of it; the prior's 6.5 mm when not measured; an
arm's own floor, as an arm is noisier than the trunk, the hands worst: with
the trunk's, a still arm behind a tracker whose hands err by 4 cm passed 3
of the trunk's floor in nearly every 10 s), or
``start_rad`` on a turn, never more than :attr:`ResponseWatch.need`; and it
has stayed so since before the stop (:meth:`ResponseWatch.displaced_since`).
A person who stops short of the expected pose after that is judged at once,
and the paper's rule learns at where they stopped; one who has not moved is
left to the timeout and the repeat, and if still not begun (judged from where
the part was when the request was first shown) to ``app.engine.no_answer``.
"""

from __future__ import annotations

import math
from collections import deque
from collections.abc import Mapping
from dataclasses import dataclass

from app.body.parts import BodyState
from app.expectation import axis_tolerance
from app.geometry import wrap_angle
from app.requests import RepositioningRequest
from app.vision.stillness import StillnessSettings

STEADY_S = 1.0  # [s] steady this long (the engine's settle time before the arm starts)
STEADY_M = 0.02  # [m] within this of the latest value (the filtered tracker wanders by a few mm)
STEADY_RAD = math.radians(3.0)  # [rad] (a filtered torso's yaw wanders by about a degree)
K_START = 3.0  # [noise floors] displaced this far in the direction asked: the answer has begun
PRIOR_NOISE_M = StillnessSettings().prior_sigma_m  # [m] the noise floor before it is measured
START_RAD = math.radians(3.0)  # [rad] turned this far: the answer has begun (3 of the yaw's 1 degree prior)


@dataclass(frozen=True)
class ResponseSettings:
    steady_s: float = STEADY_S
    steady_m: float = STEADY_M
    steady_rad: float = STEADY_RAD
    k_start: float = K_START
    start_rad: float = START_RAD


class ResponseWatch:
    """The asked part's track since a request was shown (see the module docstring)."""

    def __init__(
        self,
        request: RepositioningRequest,
        before: BodyState,
        settings: ResponseSettings = ResponseSettings(),
        noise_m: float | Mapping[str, float | None] | None = None,
    ) -> None:
        self.request = request
        self.settings = settings
        self.start = before.value(request.part, request.axis)
        e = request.expectations
        need = 0.5 * request.amount
        self.need = min(axis_tolerance(e[0].tolerance, request.axis), need) if e else need
        """Least move [m or rad] along the direction asked that counts as an answer."""
        floors = noise_m if isinstance(noise_m, Mapping) else dict.fromkeys(request.parts, noise_m)

        def start_need(part: str) -> float:
            noise = floors.get(part)
            noise = PRIOR_NOISE_M if noise is None or not math.isfinite(noise) else noise
            start = settings.start_rad if request.axis == "yaw" else settings.k_start * noise
            return min(start, self.need)

        self._start_need = {p: start_need(p) for p in request.parts}
        self.start_need = self._start_need[request.part]
        """Least move [m or rad] of the asked part along the direction asked: the answer has begun
        (each asked part's own, from its own noise floor: an arm's is larger than the trunk's)."""
        self._starts = {p: before.value(p, request.axis) for p in request.parts}
        self._displaced_since: float | None = None
        self._samples: deque[tuple[float, float]] = deque()

    def _delta(self, v: float, ref: float) -> float:
        d = v - ref
        return wrap_angle(d) if self.request.axis == "yaw" else d

    def moved(self, body: BodyState) -> float:
        """How far [m or rad] the part has moved along the direction asked since the request."""
        return self.request.sign * self._delta(body.value(self.request.part, self.request.axis), self.start)

    def begun_by(self, body: BodyState) -> bool:
        """Is an asked part displaced, in the direction asked, by its start need in ``body``?"""
        a, sign = self.request.axis, self.request.sign
        need = self._start_need
        return any(sign * self._delta(body.value(p, a), v) >= need[p] for p, v in self._starts.items())

    def displaced_since(self) -> float | None:
        """Since when [s] the answer has begun without a break (None: not now): a part the noise
        pushed past ``start_need`` and back is no beginning."""
        return self._displaced_since

    def begun(self, stopped_since: float, t: float) -> bool:
        """At t [s]: the answer has begun, and the stop the stop test reports at ``stopped_since``
        [s] came after it (a stop judged before the move began, a noise excursion's, is no stop
        short); or the part is :meth:`answered` (a move the stop test did not see: no stop of its)."""
        since = self._displaced_since
        return (since is not None and stopped_since >= since - 1e-9) or self.answered(t)

    def feed(self, t: float, body: BodyState) -> None:
        """One tracked body at time t [s] (every tick while the engine awaits the answer)."""
        if self._samples and t <= self._samples[-1][0]:
            return
        if not self.begun_by(body):
            self._displaced_since = None
        elif self._displaced_since is None:
            self._displaced_since = t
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
