"""The way home: the joint path an arm took, retraced."""

from __future__ import annotations

import numpy as np
import pytest

from app.planning.trajectory import time_parameterize
from app.ui.trail import extend_trail, way_back

V, A = np.full(7, 1.0), np.full(7, 4.0)  # [rad/s], [rad/s^2]


def traj(*points):
    return time_parameterize(np.array(points, dtype=float), V, A, 1.0)


def q(v):
    return np.full(7, float(v))


def test_forward_moves_append_their_waypoints():
    trail = extend_trail([q(0)], traj(q(0), q(1), q(2)), retrace=False)
    assert [p[0] for p in trail] == [0, 1, 2]
    assert np.allclose(way_back(trail), [q(2), q(1), q(0)])


def test_a_full_retrace_ends_at_home():
    trail = [q(0), q(1), q(2)]
    assert [p[0] for p in extend_trail(trail, traj(*way_back(trail)), retrace=True)] == [0]


def test_a_halted_retrace_keeps_the_rest_of_the_way():
    trail = [q(0), q(1), q(2)]
    back = traj(*way_back(trail))
    t_mid_first_segment = back.duration / 4
    halted = back.halt(t_mid_first_segment)
    new = extend_trail(trail, halted, retrace=True)
    stop = halted.end_q[0]
    assert 1.0 < stop < 2.0  # stopped on the segment 2 -> 1
    assert [p[0] for p in new] == pytest.approx([0, 1, stop])


def test_a_halted_forward_move_ends_where_the_arm_stopped():
    halted = traj(q(0), q(1), q(2)).halt(0.3)
    trail = extend_trail([q(0)], halted, retrace=False)
    assert np.allclose(trail[-1], halted.end_q) and len(trail) == 2
