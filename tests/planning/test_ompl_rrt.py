"""RRT-Connect rooted at several goal configurations (other IK solutions of one pose goal)."""

from __future__ import annotations

import numpy as np

from app.planning.ompl_rrt import rrt_connect

LO, HI = -np.ones(7), np.ones(7)
START = np.full(7, -0.8)
BOXED = np.full(7, 0.6)  # inside a closed shell: no path reaches it
OPEN = np.array([0.6, -0.6, 0.6, -0.6, 0.6, -0.6, 0.6])


def _valid(q: np.ndarray) -> bool:
    return not 0.15 < float(np.linalg.norm(q - BOXED)) < 0.3  # a shell around BOXED


def _free(qa: np.ndarray, qb: np.ndarray) -> bool:
    return all(_valid(qa + s * (qb - qa)) for s in np.linspace(0.0, 1.0, 60))


def test_a_boxed_in_goal_alone_is_not_reached():
    res = rrt_connect(LO, HI, _valid, START, BOXED, 0.15, 3, 0.02, 0.5, _free)
    assert not res.solved


def test_the_path_ends_at_the_open_goal_when_both_are_roots():
    res = rrt_connect(LO, HI, _valid, START, BOXED, 2.0, 3, 0.02, 0.5, _free, more_goals=(OPEN,))
    assert res.solved
    np.testing.assert_allclose(res.path[0], START)
    np.testing.assert_allclose(res.path[-1], OPEN)
    assert all(_free(a, b) for a, b in zip(res.path[:-1], res.path[1:], strict=True))
