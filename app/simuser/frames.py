"""The simulated tracker's 30 Hz frames: computed in blocks ahead, cached, handed out in order.

Frame k has time ``t0 + k / 30``. Noise-free world joints come from a
posture function of time (the user's timelines), noise from a
:class:`~app.simuser.noise.NoiseStream` indexed by k, so a frame is the same
whatever chunks the caller asks for. The posture is computed for a block of
``BLOCK`` frames at once (vectorised; a single skeleton when nothing moves),
and the block is dropped from a time on when the schedule changes
(:meth:`FrameCache.invalidate`). The dicts are built with plain Python: for
one or two frames per call numpy's per-call overhead would dominate.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any

import numpy as np

from app.geometry import Pose
from app.simuser import calibration as cal
from app.simuser.noise import NoiseStream
from app.skeleton import JOINT_NAMES, N_JOINTS, SkeletonFrame

BLOCK = 32  # frames computed ahead at once
_CONFIDENCE = dict.fromkeys(JOINT_NAMES, 1.0)


class FrameCache:
    """World and camera joints of frames k >= next_k, computed on demand."""

    def __init__(
        self,
        t0: float,
        T_world_camera: Pose,
        noise: NoiseStream,
        joints_at: Callable[[np.ndarray], np.ndarray],
        still_between: Callable[[float, float], bool],
    ) -> None:
        self.t0 = t0
        self.next_k = 0
        """The next frame index to hand out."""
        self._R_cw = T_world_camera.rotation.T  # world -> camera
        self._p_cw = -self._R_cw @ T_world_camera.position
        self._noise, self._joints_at, self._still = noise, joints_at, still_between
        self._k0 = 0  # frame index of the first cached row
        self._cam = np.empty((0, N_JOINTS, 3))
        self._world = np.empty((0, N_JOINTS, 3))
        self.last_world = joints_at(np.array([t0]))[0]
        """(15, 3) noise-free world joints of the last frame handed out."""

    def time(self, k: int) -> float:
        return self.t0 + k / cal.FPS

    def last_time(self) -> float:
        """Time [s] of the last frame handed out (-inf before the first)."""
        return self.time(self.next_k - 1) if self.next_k else -math.inf

    def index_at(self, t: float) -> int:
        """The last frame index with time <= t."""
        return math.floor((t - self.t0) * cal.FPS + 1e-6)

    def emit(self, t: float, camera: bool, lost: Callable[[float], bool]) -> list[Any]:
        """Frames with times in (last, t], without those ``lost`` says are dropped."""
        k0, k_end = self.next_k, self.index_at(t)
        if k_end < k0:
            return []
        self._ensure(k_end)
        i0, n = k0 - self._k0, k_end - k0 + 1
        if camera:
            rows = self._cam[i0 : i0 + n].tolist()
        else:
            noisy = self._world[i0 : i0 + n] + self._noise.frames(k0, n)
        out: list[Any] = []
        for j in range(n):
            tj = self.t0 + (k0 + j) / cal.FPS
            if lost(tj):
                continue
            if camera:
                joints = dict(zip(JOINT_NAMES, rows[j], strict=True))
                out.append(
                    {
                        "t": tj,
                        "frame": "camera",
                        "units": "m",
                        "joints": joints,
                        "confidence": dict(_CONFIDENCE),
                    }
                )
            else:
                out.append(SkeletonFrame(tj, noisy[j], "world"))
        self.last_world = self._world[i0 + n - 1]
        self.next_k = k_end + 1
        if self.next_k - self._k0 >= BLOCK:
            self._trim()
        return out

    def invalidate(self, t: float) -> None:
        """The schedule changed from time t on: drop cached frames at or after t (never handed-out ones)."""
        keep = max(math.ceil((t - self.t0) * cal.FPS - 1e-6), self.next_k) - self._k0
        self._cam, self._world = self._cam[: max(keep, 0)], self._world[: max(keep, 0)]

    def _ensure(self, k_end: int) -> None:
        have = self._k0 + len(self._cam)
        if have > k_end:
            return
        ks = np.arange(have, max(k_end + 1, have + BLOCK))
        ts = self.t0 + ks / cal.FPS
        if self._still(float(ts[0]), float(ts[-1])):
            world = np.broadcast_to(self._joints_at(ts[:1])[0], (len(ks), N_JOINTS, 3))
        else:
            world = self._joints_at(ts)
        cam = (world + self._noise.frames(have, len(ks))) @ self._R_cw.T + self._p_cw
        self._world = np.concatenate([self._world, world])
        self._cam = np.concatenate([self._cam, cam])

    def _trim(self) -> None:
        drop = self.next_k - self._k0
        self._cam, self._world = self._cam[drop:], self._world[drop:]
        self._k0 = self.next_k
        self._noise.release(self.next_k)
