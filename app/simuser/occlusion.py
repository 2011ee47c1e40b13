"""Tracking dropouts when the robot's arm comes between the camera and the person.

The paper (section 4.1): "there were some problems when the robot arms
occluded the field of view". The line of sight from the camera to the head
and to the torso is occluded when any robot point (gripper, wrist, elbow
positions in world) lies within ``OCCLUSION_RADIUS_M`` of that segment. Each
new occlusion loses the person with the profile's probability, for a random
time; while the arm stays in the way, another draw is made when a dropout ends.
"""

from __future__ import annotations

import numpy as np

from app.simuser import calibration as cal


def occludes(
    camera: tuple[float, float, float], targets: np.ndarray, points: np.ndarray, radius: float
) -> bool:
    """True when a point (N, 3) lies within ``radius`` [m] of a segment camera -> target (T, 3).

    The ends of each segment are left out (the camera's housing, the person's
    own body): only the middle 90 % of the line of sight counts. Plain float
    arithmetic: a handful of robot points and two targets, called every tick.
    """
    cx, cy, cz = camera
    r2 = radius * radius
    pts = np.asarray(points, dtype=float).reshape(-1, 3).tolist()
    for tx, ty, tz in np.asarray(targets, dtype=float).reshape(-1, 3).tolist():
        dx, dy, dz = tx - cx, ty - cy, tz - cz
        dd = dx * dx + dy * dy + dz * dz
        for px, py, pz in pts:
            rx, ry, rz = px - cx, py - cy, pz - cz
            along = rx * dx + ry * dy + rz * dz
            if 0.05 * dd < along < 0.95 * dd and rx * rx + ry * ry + rz * rz - along * along / dd < r2:
                return True
    return False


class Dropouts:
    """Intervals [t0, t1) without frames, drawn when occlusions start."""

    def __init__(self, rng: np.random.Generator, probability: float, mean_s: float, sd_s: float) -> None:
        self.rng = rng
        self.probability, self.mean_s, self.sd_s = probability, mean_s, sd_s
        self.intervals: list[tuple[float, float]] = []
        self._occluded = False
        self._redraw_at = -np.inf

    def update(self, t: float, occluded: bool) -> None:
        """The occlusion state at time t [s]; may start a dropout at t."""
        if not occluded:
            self._occluded = False
            return
        if self._occluded and t < self._redraw_at:
            return
        self._occluded = True  # a new occlusion, or a dropout ended with the arm still in the way
        if self.rng.random() < self.probability:
            length = max(cal.DROPOUT_MIN_S, self.rng.normal(self.mean_s, self.sd_s))
            self.intervals.append((t, t + length))
            self._redraw_at = t + length
        else:
            self._redraw_at = np.inf

    def lost(self, t: float) -> bool:
        """True when time t [s] lies inside a dropout (only the latest few can still matter)."""
        return any(t0 <= t < t1 for t0, t1 in self.intervals[-3:])
