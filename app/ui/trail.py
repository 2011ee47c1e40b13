"""The joint path an arm took from home, so that it can go back the way it came.

Every configuration on the trail was on a planned, collision-checked path
(with the person where they were then), so retracing it is the simplest safe
way home while no joint-space goal planner exists.
"""

from __future__ import annotations

import numpy as np

from app.planning.trajectory import JointTrajectory

SAME = 1e-6  # [rad] configurations closer than this are one point


def _dedupe(points: list[np.ndarray]) -> list[np.ndarray]:
    out: list[np.ndarray] = []
    for p in points:
        if not out or np.max(np.abs(out[-1] - p)) > SAME:
            out.append(np.asarray(p, dtype=float))
    return out


def extend_trail(trail: list[np.ndarray], executed: JointTrajectory, retrace: bool) -> list[np.ndarray]:
    """The trail after ``executed`` ran to its end (possibly halted early).

    ``retrace``: ``executed`` followed the trail backwards (``trail[::-1]``); the
    points it passed are dropped. Otherwise it went forwards and its waypoints are appended.
    """
    assert trail, "a trail starts at home: it has at least one configuration"
    if retrace:
        passed = len(executed.waypoints) - 1  # trail points reached, counted from the end
        return _dedupe([*trail[: max(1, len(trail) - passed)], executed.end_q])
    return _dedupe([*trail, *executed.waypoints[1:]])


def way_back(trail: list[np.ndarray]) -> np.ndarray:
    """(K, 7) joint waypoints from the trail's end back to home."""
    return np.array(trail[::-1], dtype=float)
