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

from app.body.person import BODY_DZ_SHARE
from app.errors import InvalidInputError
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
    """Independent AR(1) processes (one per element of a flat vector), continued block after block.

    Vectorised over time in chunks of ``_CHUNK`` steps with the closed form
    x[k] = a^k (a x[-1] + sum_{j <= k} a^-j w[j]) (a^-j stays small over a chunk).
    """

    _CHUNK = 32

    def __init__(self, rng: np.random.Generator, sd: np.ndarray, tau: np.ndarray):
        self.rng = rng
        self.a = np.exp(-1.0 / (cal.FPS * np.asarray(tau, dtype=float)))
        self.b = np.sqrt(1.0 - self.a * self.a)
        self.sd = np.asarray(sd, dtype=float)
        self.last = rng.standard_normal(self.sd.shape)  # a stationary virtual sample before the first
        k = np.arange(self._CHUNK)[:, None]
        self._pow = self.a[None, :] ** k  # (CHUNK, size) a^k
        self._inv = 1.0 / self._pow

    def draw(self, n: int) -> np.ndarray:
        """(n, size) next n samples; n a multiple of the chunk length."""
        w = self.rng.standard_normal((n, self.sd.size)) * self.b
        x = np.empty_like(w)
        prev, L = self.last, self._CHUNK
        for c in range(0, n, L):
            x[c : c + L] = self._pow * (self.a * prev + np.cumsum(w[c : c + L] * self._inv, axis=0))
            prev = x[c + L - 1]
        self.last = prev.copy()
        value: np.ndarray = x * self.sd
        return value


class NoiseStream:
    """Noise per frame k: tracker noise + body sway + hand tremor, world axes [m].

    Tracker noise has a part common to the whole skeleton (a skeleton tracker
    fits the whole body at once, so its errors are largely shared between
    joints: ``NOISE_COMMON_SHARE`` of the smallest joint variance) and an
    independent part per joint making up the rest of each joint's variance.
    Only the independent part tilts the body-part orientations vision
    computes from pairs of joints.
    """

    # Layout of the flat vector: per-joint (45), common (3), sway (2), hand tremor (6).
    _J, _C, _S, _T = slice(0, 45), slice(45, 48), slice(48, 50), slice(50, 56)

    def __init__(self, rng: np.random.Generator, joint_sd: np.ndarray, tremor_m: float) -> None:
        sd = np.asarray(joint_sd, dtype=float)
        common = float(np.sqrt(cal.NOISE_COMMON_SHARE) * sd.min())
        own = np.sqrt(np.maximum(sd * sd - common * common, 0.0))
        sds = np.concatenate([np.repeat(own, 3), np.full(3, common), np.full(8, tremor_m)])
        taus = np.concatenate(
            [
                np.full(45, cal.NOISE_TAU_S),
                np.full(3, cal.NOISE_COMMON_TAU_S),
                np.full(2, cal.SWAY_TAU_S),
                np.full(6, cal.HAND_TREMOR_TAU_S),
            ]
        )
        self._ar = _AR1(rng, sds, taus)
        self._k0 = 0  # frame index of self._buf[0]
        self._buf = np.empty((0, N_JOINTS, 3))

    def _block(self) -> np.ndarray:
        x = self._ar.draw(BLOCK)
        out: np.ndarray = x[:, self._J].reshape(BLOCK, N_JOINTS, 3) + x[:, None, self._C]
        out[:, :, :2] += x[:, None, self._S] * _SWAY_SHARE[None, :, None]
        out[:, _HANDS] += x[:, self._T].reshape(BLOCK, 2, 3)
        return out

    def frames(self, k0: int, n: int) -> np.ndarray:
        """(n, 15, 3) noise of frames k0 .. k0 + n - 1 (not before the last :meth:`release`)."""
        if k0 < self._k0:
            raise InvalidInputError(f"noise for frame {k0} was already released (oldest kept: {self._k0})")
        while self._k0 + self._buf.shape[0] < k0 + n:
            self._buf = np.concatenate([self._buf, self._block()])
        return self._buf[k0 - self._k0 : k0 - self._k0 + n]

    def release(self, k: int) -> None:
        """Frames before k will not be asked for again."""
        drop = min(max(0, k - self._k0), self._buf.shape[0])
        if drop:
            self._buf, self._k0 = self._buf[drop:], self._k0 + drop
