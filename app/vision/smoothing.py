"""Skeleton jitter filter: a constant-velocity Kalman filter per joint coordinate.

Every joint coordinate is an independent constant-velocity state (position,
velocity) observed with white noise, filtered with the filter's
steady-state gains (the alpha-beta filter):

    predicted  p = x + v          (per frame)
    residual   r = z - p
    x <- p + alpha r,   v <- v + beta r

with beta from alpha by the optimal steady-state relation of the
constant-velocity Kalman filter (Kalata 1984, "The tracking index",
IEEE Trans. AES 20(2)): beta = 2 (2 - alpha) - 4 sqrt(1 - alpha). One
gain pair serves all 45 coordinates, so a frame costs a few numpy calls.

Why this filter and not a plain low-pass: a constant-velocity model has no
steady-state lag on a move at constant speed, so the filtered joint follows
a deliberate move closely once it is under way; only its onset is seen late
(the transient: ``onset_lag_frames``). The halt latency benchmark
(``python -m app bench stillness``) measures that lag end to end.

Only joints with confidence >= ``min_confidence`` update; an untrusted
joint coasts on its prediction for at most ``max_coast_s`` and then holds.
A gap between frames longer than ``max_gap_s`` (a dropout) restarts the
filter at the next frame's joints: no velocity is carried over a gap.
"""

from __future__ import annotations

import math

import numpy as np

from app.errors import InvalidInputError
from app.skeleton import SkeletonFrame

DEFAULT_ALPHA = 0.35  # beta 0.076: white jitter of one frame is cut to ~0.5 of its sd, onset lag ~2 frames


def beta_for(alpha: float) -> float:
    """The steady-state velocity gain of a constant-velocity Kalman filter with position gain alpha."""
    return 2.0 * (2.0 - alpha) - 4.0 * math.sqrt(1.0 - alpha)


def onset_lag_frames(alpha: float, threshold: float = 0.5) -> int:
    """Frames until the filtered position has followed ``threshold`` of a step (the transient's lag)."""
    beta = beta_for(alpha)
    x = v = 0.0
    for k in range(1, 1000):
        p = x + v
        r = 1.0 - p
        x, v = p + alpha * r, v + beta * r
        if x >= threshold:
            return k
    raise AssertionError("an alpha-beta filter with 0 < alpha < 1 follows a step")


class JointFilter:
    """Filtered world joints of one skeleton stream."""

    def __init__(
        self,
        alpha: float = DEFAULT_ALPHA,
        min_confidence: float = 0.5,
        max_gap_s: float = 0.2,
        max_coast_s: float = 0.2,
        lead_frames: float = 0.0,
    ):
        if not (math.isfinite(alpha) and 0.0 < alpha <= 1.0):
            raise InvalidInputError(f"joint filter alpha must be in (0, 1]; got {alpha!r}")
        self.alpha, self.beta = alpha, beta_for(alpha)
        self.min_confidence, self.max_gap_s, self.max_coast_s = min_confidence, max_gap_s, max_coast_s
        self.lead_frames = lead_frames
        self.reset()

    def reset(self) -> None:
        self._x: np.ndarray | None = None  # (15, 3) [m]
        self._v: np.ndarray | None = None  # (15, 3) [m per frame]
        self._t: float | None = None
        self._coast = np.zeros(0)

    def update(self, frame: SkeletonFrame) -> SkeletonFrame:
        """The frame with its joints filtered (same time, frame and confidence)."""
        z = frame.joints
        t = float(frame.t)
        if self._x is None or self._t is None or t - self._t > self.max_gap_s:
            self._x, self._v = z.copy(), np.zeros_like(z)
            self._coast = np.zeros(len(z))
        elif (frame.confidence >= self.min_confidence).all():  # the usual frame: every joint trusted
            p = self._x + self._v
            r = z - p
            self._x, self._v = p + self.alpha * r, self._v + self.beta * r
            self._coast[:] = 0.0
        else:
            ok = frame.confidence >= self.min_confidence
            p = self._x + self._v
            r = z - p
            self._coast = np.where(ok, 0.0, self._coast + (t - self._t))
            hold = ~ok & (self._coast > self.max_coast_s)
            r[~ok] = 0.0
            self._x = np.where(hold[:, None], self._x, p + self.alpha * r)
            self._v = np.where(hold[:, None], 0.0, self._v + self.beta * r)
        self._t = t
        out = self._x + self.lead_frames * self._v if self.lead_frames else self._x.copy()
        return SkeletonFrame(t, out, frame.frame, frame.confidence)
