"""Tracker noise, postural sway and hand tremor, indexed by frame number.

Everything is additive on the 15 joints in world [m] (rotate it into the
camera frame once per block: it is isotropic except the sway, which is
horizontal in world). Each component is a first-order autoregressive
process x[k] = a x[k-1] + sqrt(1 - a^2) sd w[k], a = exp(-dt / tau), started
in its stationary state, so ``sd`` is the standard deviation of every sample
and ``tau`` [s] its correlation time. Sizes and time constants:
``app.simuser.calibration``.

Noise is drawn in fixed blocks of frames in order, so frame k gets the same
noise whatever chunks the caller asks for: a seed fixes the whole stream.
"""

from __future__ import annotations

import numpy as np
from scipy.signal import lfilter

from app.body.person import BODY_DZ_SHARE
from app.simuser import calibration as cal
from app.skeleton import JOINT_NAMES, N_JOINTS

BLOCK = 256  # frames drawn at once


def joint_noise_sd(trunk: float, limb: float, hand: float) -> np.ndarray:
    """(15,) sd [m] per joint: hands and feet ``hand``, elbows and knees ``limb``, the rest ``trunk``."""
    sd = np.full(N_JOINTS, trunk)
    for i, n in enumerate(JOINT_NAMES):
        if n.endswith(("hand", "foot")):
            sd[i] = hand
        elif n.endswith(("elbow", "knee")):
            sd[i] = limb
    return sd


_SWAY_SHARE = BODY_DZ_SHARE  # sway pivots about the ankles: feet still, knees half
_HANDS = np.array([JOINT_NAMES.index("left_hand"), JOINT_NAMES.index("right_hand")])


class _AR1:
    """Vectorised AR(1) processes of a given shape, continued block after block."""

    def __init__(self, rng: np.random.Generator, shape: tuple[int, ...], sd: np.ndarray | float, tau: float):
        self.rng, self.shape = rng, shape
        self.a = float(np.exp(-1.0 / (cal.FPS * tau)))
        self.sd = np.broadcast_to(np.asarray(sd, dtype=float), shape)
        self.last: np.ndarray | None = None  # unit-variance state after the last block

    def draw(self, n: int) -> np.ndarray:
        if self.last is None:  # a stationary virtual sample before the first one
            self.last = self.rng.standard_normal(self.shape)
        w = self.rng.standard_normal((n, *self.shape))
        b = np.sqrt(1.0 - self.a * self.a)
        x, _ = lfilter([b], [1.0, -self.a], w, axis=0, zi=(self.a * self.last)[None])
        self.last = x[-1].copy()
        return x * self.sd


class NoiseStream:
    """Noise per frame k: tracker noise per joint + body sway + hand tremor, world axes [m]."""

    def __init__(self, rng: np.random.Generator, joint_sd: np.ndarray, tremor_m: float) -> None:
        self._tracker = _AR1(rng, (N_JOINTS, 3), np.asarray(joint_sd)[:, None], cal.NOISE_TAU_S)
        self._sway = _AR1(rng, (2,), tremor_m, cal.SWAY_TAU_S)
        self._tremor = _AR1(rng, (2, 3), tremor_m, cal.HAND_TREMOR_TAU_S)
        self._k0 = 0  # frame index of self._buf[0]
        self._buf = np.empty((0, N_JOINTS, 3))

    def _block(self) -> np.ndarray:
        n = BLOCK
        out = self._tracker.draw(n)
        sway = self._sway.draw(n)
        out[:, :, :2] += sway[:, None, :] * _SWAY_SHARE[None, :, None]
        out[:, _HANDS] += self._tremor.draw(n)
        return out

    def frames(self, k0: int, n: int) -> np.ndarray:
        """(n, 15, 3) noise of frames k0 .. k0 + n - 1; k0 must not go back below an earlier k0."""
        if k0 < self._k0:
            raise ValueError(f"noise for frame {k0} was already discarded (oldest kept: {self._k0})")
        while self._k0 + self._buf.shape[0] < k0 + n:
            self._buf = np.concatenate([self._buf, self._block()])
        drop = k0 - self._k0
        self._buf, self._k0 = self._buf[drop:], k0
        return self._buf[:n]
