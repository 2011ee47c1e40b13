"""Is the user stopped or moving? (paper section 3.1, DESIGN section 3)

A body part is **stopped** at t when every sample in [t - gamma, t] lies
within epsilon of the sample at t: position by Euclidean distance
(< ``epsilon_m``), orientation by the rotation angle between the two
quaternions (< ``epsilon_rad``, q == -q). The **user** is stopped when all
four parts are. Two more rules make it safe on a real stream: the window
must be covered (a sample older than t - gamma has been seen) and have no
gap between samples longer than ``max_gap_s``; otherwise the part counts as
moving (after a tracker dropout the robot waits a full gamma again).

Constant time per frame. The window is a queue made of two stacks, each
entry a vector v of all parts' 7 pose dimensions (position, and the
quaternion sign-aligned with the part's previous sample) and the time gap
to the previous sample, stored as [v, -v]. The stacks carry running
element-wise maxima, so the window's per-dimension extent (max and min) is
known in amortised O(1), vectorised over all dimensions. Per part, the
largest per-dimension deviation from the sample at t is a lower bound of the largest distance,
and the norm of those deviations an upper bound: below epsilon -> stopped,
lower bound at or above -> moving. Only in the band between (a part moving
at about epsilon) is the window scanned exactly, one vectorised pass over
<= gamma x 30 samples; ``exact_checks`` counts those.

One addition to the paper: a part is reported stopped once its condition
has held for ``confirm_s`` (0.1 s, 3 frames at 30 Hz). Without it a slow
start (1 cm per frame) is briefly "stopped" a frame after it was first seen
moving, as the new sample lies within epsilon of the whole still past;
``confirm_s=0`` is the paper's rule exactly. Going from stopped to moving is
never delayed.

Defaults, set on the Kinect v2 recordings of ``data/kinect2`` (tests in
tests/vision/test_stop.py): gamma 0.6 s, epsilon 4 cm, 10 degrees. With
gamma 0.3 s a hand held up for a moment already counts as stopped (the first
hand raise of joints.csv splits in two, so do the gestures of Ges02/Ges05);
with 1.0 s every stop is reported 0.4 s later. With epsilon 3 cm the jitter
of a still torso (Ges06) reads as a move; 5 cm misses slow arm motion
(Ges03's right arm stops mid-gesture).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal

import numpy as np

from app.body.parts import BODY_PARTS, BodyState
from app.errors import InvalidInputError, UnknownNameError

StopState = Literal["stopped", "moving"]
USER = "user"
STOP_PARTS: tuple[str, ...] = (*BODY_PARTS, USER)
_NP = len(BODY_PARTS)
_D = 7 * _NP + 1  # pose dimensions of every part, then the gap to the previous sample
_GROUP_STARTS = np.array([k for i in range(_NP) for k in (7 * i, 7 * i + 3)] + [7 * _NP])
_GROUP_SUMS = np.zeros((_D, 2 * _NP))  # dev^2 @ this: squared norm per (part, position|quat) group
_QUAT_DOTS = np.zeros((_D, _NP))  # (v * last) @ this: quaternion dot product per part
for _i in range(_NP):
    _GROUP_SUMS[7 * _i : 7 * _i + 3, 2 * _i] = 1.0
    _GROUP_SUMS[7 * _i + 3 : 7 * _i + 7, 2 * _i + 1] = 1.0
    _QUAT_DOTS[7 * _i + 3 : 7 * _i + 7, _i] = 1.0


@dataclass(frozen=True)
class StopTransition:
    """A part (or the whole user) changed between stopped and moving."""

    part: str
    """A body part name, or "user" for all parts together."""
    t: float
    """Time [s] of the sample at which the change was detected."""
    state: StopState
    """The new state."""


class _MaxQueue:
    """FIFO of (t, row) with the element-wise max of its rows in O(1) amortised.

    Rows are [v, -v], so one max gives both the window's maxima and minima.
    A queue made of two stacks: every row lives in one growing buffer; the
    window is ``buf[start:n]``, the back stack ``buf[back:n]`` carries a
    running max, the front stack ``buf[start:back]`` suffix maxima made when
    the back stack is moved over. When the buffer is full the window is moved
    to its start (O(window) once per ``capacity`` pushes).
    """

    def __init__(self, capacity: int = 256) -> None:
        self.buf = np.zeros((capacity, 2 * _D))
        self.t: list[float] = [0.0] * capacity
        self.start = self.back = self.n = self.front0 = 0
        self.back_max = np.zeros(2 * _D)
        self.front_max = np.zeros((0, 2 * _D))

    def __len__(self) -> int:
        return self.n - self.start

    def push(self, t: float, row: np.ndarray) -> None:
        if self.n == len(self.t):
            self._compact()
        self.buf[self.n] = row
        self.t[self.n] = t
        self.back_max = row if self.n == self.back else np.maximum(self.back_max, row)
        self.n += 1

    def pop_older(self, t_min: float) -> bool:
        """Drop rows older than ``t_min``; whether any was dropped."""
        dropped = False
        while self.t[self.start] < t_min:
            if self.start == self.back:  # move the back stack over, with suffix maxima
                self.front_max = np.maximum.accumulate(self.buf[self.back : self.n][::-1], axis=0)[::-1]
                self.front0, self.back = self.back, self.n
            self.start += 1
            dropped = True
        return dropped

    def maximum(self) -> np.ndarray:
        if self.start == self.back:
            return self.back_max
        front = self.front_max[self.start - self.front0]
        return front if self.back == self.n else np.asarray(np.maximum(front, self.back_max))

    def samples(self) -> np.ndarray:
        """(n, D) view of every vector in the window, oldest first."""
        return self.buf[self.start : self.n, :_D]

    def _compact(self) -> None:
        live, shift = self.n - self.start, self.start
        if live * 2 > len(self.t):  # mostly live samples: grow
            self.buf = np.concatenate([self.buf, np.zeros_like(self.buf)])
            self.t += [0.0] * len(self.t)
        self.buf[:live] = self.buf[self.start : self.n].copy()
        self.t[:live] = self.t[self.start : self.n]
        self.start, self.back, self.n, self.front0 = 0, self.back - shift, live, self.front0 - shift


class StopDetector:
    """Stopped / moving per body part and for the user, fed one BodyState per frame."""

    def __init__(
        self,
        gamma_s: float = 0.6,
        epsilon_m: float = 0.04,
        epsilon_rad: float = math.radians(10.0),
        max_gap_s: float = 0.2,
        confirm_s: float = 0.1,
    ):
        for name, v in (("gamma_s", gamma_s), ("epsilon_m", epsilon_m), ("epsilon_rad", epsilon_rad)):
            if not (math.isfinite(v) and v > 0):
                raise InvalidInputError(f"stop detector {name} must be positive; got {v!r}")
        if not (math.isfinite(max_gap_s) and max_gap_s > 0):
            raise InvalidInputError(f"stop detector max_gap_s must be positive; got {max_gap_s!r}")
        if not (math.isfinite(confirm_s) and 0 <= confirm_s < gamma_s):
            raise InvalidInputError(f"stop detector confirm_s must be in [0, gamma_s); got {confirm_s!r}")
        if epsilon_rad >= math.pi:
            raise InvalidInputError(f"stop detector epsilon_rad must be < pi; got {epsilon_rad!r}")
        self.gamma_s, self.epsilon_m, self.epsilon_rad = gamma_s, epsilon_m, epsilon_rad
        self.max_gap_s, self.confirm_s = max_gap_s, confirm_s
        self._eps_m = self._eps_rad = np.zeros(0)
        self.set_thresholds(np.full(_NP, epsilon_m), np.full(_NP, epsilon_rad))
        self.exact_checks = 0
        self.reset()

    def reset(self) -> None:
        """Forget the history: every part is moving until gamma of stillness is seen again."""
        self._queue = _MaxQueue()
        self._last: np.ndarray | None = None
        self._last_t: float | None = None
        self._covered = False
        self._stopped = dict.fromkeys(STOP_PARTS, False)
        self._previous = [False] * _NP
        self._since: list[float | None] = [None] * _NP  # since when each part's condition has held [s]
        self.holds: tuple[bool, ...] = (False,) * _NP

    def is_stopped(self, part: str = USER) -> bool:
        if part not in self._stopped:
            raise UnknownNameError("stop part", part, STOP_PARTS)
        return self._stopped[part]

    def set_thresholds(self, epsilon_m: np.ndarray, epsilon_rad: np.ndarray) -> None:
        """Thresholds per part (BODY_PARTS order) [m] and [rad], e.g. raised with a measured noise floor."""
        eps = np.asarray(epsilon_m, dtype=float)
        rad = np.asarray(epsilon_rad, dtype=float)
        assert eps.shape == rad.shape == (_NP,) and (eps > 0).all() and ((rad > 0) & (rad < math.pi)).all()
        if np.array_equal(eps, self._eps_m) and np.array_equal(rad, self._eps_rad):
            return
        self._eps_m, self._eps_rad = eps.copy(), rad.copy()
        chord = 2.0 * np.sin(rad / 4.0)  # |q_k - q_t| at angle epsilon, signs aligned
        flip = np.sqrt(2.0 + 2.0 * np.cos(rad / 2.0))  # ... with opposite signs
        self._thr = np.stack([eps, chord], axis=1).ravel()  # per (part, position|quat) group
        self._thr2 = self._thr**2
        self._flip2 = np.stack([np.full(_NP, np.inf), flip**2], axis=1).ravel()
        self._cos_half = np.cos(rad / 2.0)

    def update(self, state: BodyState, moving: np.ndarray | None = None) -> list[StopTransition]:
        """Add one sample; the transitions it causes (empty most of the time).

        ``moving`` (4,) bool, optional: parts another test (the onset test of
        app.vision.stillness) sees moving at this sample; their condition does not hold.
        """
        t = float(state.t)
        if self._last_t is not None and not t > self._last_t:
            raise InvalidInputError(f"stop detector: t must increase; got {t} after {self._last_t}")
        v = self._vector(state, t)
        q = self._queue
        q.push(t, np.concatenate([v, -v]))
        if q.pop_older(t - self.gamma_s):
            self._covered = True
        holds = self._decide(v) if self._covered else [False] * _NP
        self.holds = tuple(holds)  # the paper's condition per part at this sample (before ``moving``)
        if moving is not None:
            holds = [h and not bool(m) for h, m in zip(holds, moving, strict=True)]
        stopped = []
        for i, h in enumerate(holds):
            since = self._since[i] if h else None
            if h and since is None:
                since = t
            self._since[i] = since
            stopped.append(since is not None and t - since >= self.confirm_s - 1e-9)
        return self._transitions(t, stopped)

    def _vector(self, state: BodyState, t: float) -> np.ndarray:
        arrays: list[np.ndarray | tuple[float]] = []
        for name in BODY_PARTS:
            p = state.parts[name]
            arrays += [p.position, p.quat]
        arrays.append((0.0 if self._last_t is None else t - self._last_t,))
        v = np.concatenate(arrays)
        if self._last is not None:  # sign continuity of each quaternion (q == -q)
            dots = ((v * self._last) @ _QUAT_DOTS).tolist()
            for i, d in enumerate(dots):
                if d < 0:
                    v[7 * i + 3 : 7 * i + 7] *= -1.0
        self._last, self._last_t = v, t
        return v

    def _decide(self, v: np.ndarray) -> list[bool]:
        """Per part: does the paper's condition hold at this sample?"""
        m = self._queue.maximum()  # [max v, -min v] over the window
        w = m + np.concatenate([-v, v])
        dev = np.maximum(w[:_D], w[_D:])  # largest |v_k - v| per dimension
        if m[_D - 1] > self.max_gap_s:  # a dropout inside the window
            return [False] * _NP
        lower = np.maximum.reduceat(dev, _GROUP_STARTS)[:-1]  # per (part, position|quat) group
        upper2 = (dev * dev) @ _GROUP_SUMS
        below = (upper2 < self._thr2).tolist()
        above = ((lower >= self._thr) & (upper2 < self._flip2)).tolist()
        holds = []
        for i in range(_NP):
            if below[2 * i] and below[2 * i + 1]:
                holds.append(True)
            elif above[2 * i] or above[2 * i + 1]:
                holds.append(False)
            else:
                holds.append(self._exact(v, i))
        return holds

    def _exact(self, v: np.ndarray, i: int) -> bool:
        """The paper's test by a scan of the window, for part i."""
        self.exact_checks += 1
        w = self._queue.samples()[:, 7 * i : 7 * i + 7]
        d = w[:, :3] - v[7 * i : 7 * i + 3]
        if float((d * d).sum(axis=1).max()) >= self._eps_m[i] ** 2:
            return False
        dots = np.abs(w[:, 3:] @ v[7 * i + 3 : 7 * i + 7])
        return bool(dots.min() > self._cos_half[i])

    def _transitions(self, t: float, stopped: list[bool]) -> list[StopTransition]:
        if stopped == self._previous:
            return []
        self._previous = stopped
        out: list[StopTransition] = []
        now: dict[str, bool] = dict(zip(BODY_PARTS, stopped, strict=True))
        now[USER] = all(stopped)
        for part in STOP_PARTS:
            if now[part] != self._stopped[part]:
                out.append(StopTransition(part, t, "stopped" if now[part] else "moving"))
                self._stopped[part] = now[part]
        return out
