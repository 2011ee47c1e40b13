"""Shortcutting: fewer waypoints, same endpoints, only free segments, and it keeps to its budget."""

from __future__ import annotations

import numpy as np

from app.planning.simplify import path_length, shortcut_path

WALL_X = 0.5  # an obstacle: joint 0 in [0.45, 0.55] is forbidden while joint 1 < 0.8


def _blocked(q: np.ndarray) -> bool:
    return abs(q[0] - WALL_X) < 0.05 and q[1] < 0.8


def _segment_free(qa: np.ndarray, qb: np.ndarray) -> bool:
    return not any(_blocked(qa + s * (qb - qa)) for s in np.linspace(0, 1, 200))


def _zigzag() -> np.ndarray:
    """Around the wall with many needless waypoints."""
    pts = [
        (0.0, 0.0),
        (0.1, 0.3),
        (0.2, 0.6),
        (0.3, 0.9),
        (0.5, 1.0),
        (0.7, 0.9),
        (0.8, 0.6),
        (0.9, 0.3),
        (1.0, 0.0),
    ]
    return np.array([[x, y, 0, 0, 0, 0, 0] for x, y in pts], dtype=float)


def test_shortcuts_remove_waypoints_and_keep_the_path_free():
    path = _zigzag()
    res = shortcut_path(path, _segment_free, budget_s=1.0)
    assert len(res.path) < len(path)
    np.testing.assert_array_equal(res.path[0], path[0])
    np.testing.assert_array_equal(res.path[-1], path[-1])
    assert all(_segment_free(a, b) for a, b in zip(res.path[:-1], res.path[1:], strict=True))
    assert path_length(res.path) < path_length(path)
    assert not _segment_free(path[0], path[-1])  # the wall is really in the way


def test_random_shortcuts_shorten_further_and_are_reproducible():
    a = shortcut_path(_zigzag(), _segment_free, budget_s=1.0, seed=4, random_tries=20)
    b = shortcut_path(_zigzag(), _segment_free, budget_s=1.0, seed=4, random_tries=20)
    np.testing.assert_array_equal(a.path, b.path)
    base = shortcut_path(_zigzag(), _segment_free, budget_s=1.0)
    assert path_length(a.path) <= path_length(base.path) + 1e-12
    assert all(_segment_free(p, q) for p, q in zip(a.path[:-1], a.path[1:], strict=True))


def test_zero_budget_returns_the_path_unchanged():
    res = shortcut_path(_zigzag(), _segment_free, budget_s=0.0)
    np.testing.assert_array_equal(res.path, _zigzag())
    assert res.segment_checks == 0


def test_an_exhausted_budget_stops_early_with_a_valid_path():
    calls = []

    def slow_free(qa, qb):
        calls.append(1)
        return _segment_free(qa, qb)

    res = shortcut_path(_zigzag(), slow_free, budget_s=1e-9)
    assert res.budget_hit
    assert len(calls) <= 1  # the budget is looked at before every check
    np.testing.assert_array_equal(res.path[0], _zigzag()[0])
    np.testing.assert_array_equal(res.path[-1], _zigzag()[-1])
