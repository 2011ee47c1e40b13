"""Shortcutting of a joint-space path within a time budget.

OMPL's ``SimpleSetup.simplifySolution(t)`` ignores its budget (LIBRARY_NOTES),
so simplification is ours: (1) greedy vertex reduction (from each kept
waypoint, connect to the farthest later waypoint whose straight segment is
free), then, only if asked (``random_tries`` > 0), (2) seeded random
shortcuts between points on two different segments while the budget lasts.
Random shortcuts shorten the path but add waypoints, and the trajectory
rests at every waypoint (``app.planning.trajectory``), so they are off by
default: vertex reduction alone gives the fewest stops. A shortcut is taken only when its segment
passes ``segment_free`` (the planner passes the dense check, so a simplified
path rarely fails the final re-check). The budget is the calling thread's
CPU time, capped at 4x in wall-clock time (``app.budget``), so that a busy
host simplifies as far as a quiet one; it is looked at before every segment
check, and one check may overrun it by its own duration (about a
millisecond). Segments of the input path are assumed free (the planner
checked them); the final dense re-check verifies everything.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from app.budget import Budget

SegmentFree = Callable[[np.ndarray, np.ndarray], bool]
MIN_GAIN_RAD = 1e-3  # [rad] a random shortcut must shorten the path by this much (so the phase ends)


@dataclass(frozen=True)
class SimplifyResult:
    path: np.ndarray
    """(K', 7) simplified path [rad], same start and goal."""
    elapsed_ms: float
    """Wall-clock time spent [ms]."""
    segment_checks: int
    """Candidate shortcuts checked."""
    budget_hit: bool
    """Stopped because the budget ran out (the path may be simplifiable further)."""


def path_length(path: np.ndarray) -> float:
    """Sum of joint-space (L2) segment lengths [rad]."""
    return float(np.sum(np.linalg.norm(np.diff(path, axis=0), axis=1))) if len(path) > 1 else 0.0


def _reduce_vertices(path: np.ndarray, free: SegmentFree, budget: Budget) -> tuple[np.ndarray, int]:
    keep = [0]
    i, checks, last = 0, 0, len(path) - 1
    while i < last:
        nxt = i + 1
        for j in range(last, i + 1, -1):
            if not budget.left():
                return np.vstack([path[keep], path[i + 1 :]]), checks
            checks += 1
            if free(path[i], path[j]):
                nxt = j
                break
        keep.append(nxt)
        i = nxt
    return path[keep], checks


def _point_at(path: np.ndarray, cum: np.ndarray, d: float) -> tuple[int, np.ndarray]:
    """Segment index and configuration at arc length d along the path."""
    k = int(np.clip(np.searchsorted(cum, d, side="right") - 1, 0, len(path) - 2))
    seg = cum[k + 1] - cum[k]
    s = 0.0 if seg <= 0 else (d - cum[k]) / seg
    return k, path[k] + s * (path[k + 1] - path[k])


def _random_shortcuts(
    path: np.ndarray, free: SegmentFree, budget: Budget, rng: np.random.Generator, max_failures: int
) -> tuple[np.ndarray, int]:
    checks, failures = 0, 0
    while len(path) > 2 and failures < max_failures and budget.left():
        cum = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(path, axis=0), axis=1))])
        a, b = np.sort(rng.uniform(0.0, cum[-1], 2))
        ka, qa = _point_at(path, cum, a)
        kb, qb = _point_at(path, cum, b)
        gain = (b - a) - float(np.linalg.norm(qb - qa))
        if kb <= ka or gain < MIN_GAIN_RAD:  # same segment, or too little to gain
            failures += 1
            continue
        checks += 1
        if free(qa, qb):
            path = np.vstack([path[: ka + 1], qa, qb, path[kb + 1 :]])
            failures = 0
        else:
            failures += 1
    return path, checks


def shortcut_path(
    path: np.ndarray, segment_free: SegmentFree, budget_s: float, seed: int = 0, random_tries: int = 0
) -> SimplifyResult:
    """Simplify a (K, 7) path, keeping its endpoints, within ``budget_s`` [s] of CPU time (0: none).

    ``random_tries``: consecutive failed random shortcuts after which phase (2) stops (0: skip it).
    """
    path = np.asarray(path, dtype=float)
    budget = Budget(budget_s)
    if len(path) <= 2 or budget_s <= 0:
        return SimplifyResult(path.copy(), budget.wall_s() * 1e3, 0, False)
    path, n1 = _reduce_vertices(path, segment_free, budget)
    n2 = 0
    if random_tries > 0:
        rng = np.random.default_rng(seed)
        path, n2 = _random_shortcuts(path, segment_free, budget, rng, random_tries)
    return SimplifyResult(path, budget.wall_s() * 1e3, n1 + n2, budget.hit is not None)
