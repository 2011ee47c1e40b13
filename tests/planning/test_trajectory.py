"""Timed trajectories: within the limits everywhere, sampled anywhere, halted smoothly on the path."""

from __future__ import annotations

import pickle

import numpy as np
import pytest

from app.errors import InvalidInputError
from app.planning.trajectory import JointTrajectory, time_parameterize

VMAX = np.array([1.5, 1.5, 1.5, 1.5, 4.0, 4.0, 4.0])  # Baxter's URDF [rad/s]
AMAX = np.full(7, 8.0)  # [rad/s^2]
RATIO = 0.3
DT = 1e-3


def _path(seed: int = 0, k: int = 4) -> np.ndarray:
    rng = np.random.default_rng(seed)
    return np.cumsum(rng.uniform(-0.8, 0.8, (k, 7)), axis=0)


def _dense(traj: JointTrajectory, t_end: float | None = None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    ts = np.arange(-0.05, (traj.duration if t_end is None else t_end) + 0.05, DT)
    q, qd = traj.sample_many(ts)
    return ts, q, qd


def _within_limits(traj: JointTrajectory) -> None:
    _, q, qd = _dense(traj)
    assert np.all(np.abs(qd) <= VMAX * RATIO * (1 + 1e-9))
    assert np.all(np.abs(np.diff(q, axis=0)) / DT <= VMAX * RATIO * (1 + 1e-6))  # velocity is honest
    assert np.all(np.abs(np.diff(qd, axis=0)) / DT <= AMAX * RATIO * (1 + 1e-6))


def _on_path(q: np.ndarray, path: np.ndarray, tol: float = 1e-9) -> bool:
    """q lies on one of the path's straight segments."""
    for a, b in zip(path[:-1], path[1:], strict=True):
        d = b - a
        s = float(np.clip(np.dot(q - a, d) / np.dot(d, d), 0.0, 1.0))
        if np.max(np.abs(a + s * d - q)) <= tol:
            return True
    return False


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_trajectory_passes_every_waypoint_within_limits(seed):
    path = _path(seed)
    traj = time_parameterize(path, VMAX, AMAX, RATIO)
    _within_limits(traj)
    np.testing.assert_allclose(traj.sample(0.0)[0], path[0])
    np.testing.assert_allclose(traj.sample(traj.duration)[0], path[-1])
    _, q, _ = _dense(traj)
    assert all(_on_path(x, path, 1e-7) for x in q[::25])  # never cuts a corner


def test_sampling_is_clamped_and_at_rest_outside_the_motion():
    path = _path(3)
    traj = time_parameterize(path, VMAX, AMAX, RATIO)
    q0, qd0 = traj.sample(-5.0)
    q1, qd1 = traj.sample(traj.duration + 5.0)
    np.testing.assert_allclose(q0, path[0])
    np.testing.assert_allclose(q1, path[-1])
    assert not qd0.any() and not qd1.any()


def test_short_and_long_segments_use_triangle_and_trapezoid_profiles():
    short = np.array([np.zeros(7), np.full(7, 0.01)])
    long = np.array([np.zeros(7), np.full(7, 2.0)])
    for path in (short, long):
        traj = time_parameterize(path, VMAX, AMAX, RATIO)
        _within_limits(traj)
    # the long move reaches the joint speed limit of the slowest joints
    _, _, qd = _dense(time_parameterize(long, VMAX, AMAX, RATIO))
    assert np.max(np.abs(qd[:, 0])) == pytest.approx(VMAX[0] * RATIO, rel=1e-6)


def test_faster_speed_ratio_gives_a_shorter_motion():
    path = _path(4)
    slow = time_parameterize(path, VMAX, AMAX, 0.3)
    fast = time_parameterize(path, VMAX, AMAX, 1.0)
    assert fast.duration < slow.duration


@pytest.mark.parametrize("fraction", [0.0, 0.05, 0.3, 0.5, 0.77, 0.999])
def test_halt_stops_smoothly_on_the_path(fraction):
    path = _path(5)
    traj = time_parameterize(path, VMAX, AMAX, RATIO)
    t_halt = fraction * traj.duration
    halted = traj.halt(t_halt)
    _within_limits(halted)
    assert halted.duration <= traj.duration + 1e-9
    # identical up to the halt, then on the original path, then at rest
    ts = np.arange(0.0, t_halt, DT)
    np.testing.assert_allclose(halted.sample_many(ts)[0], traj.sample_many(ts)[0], atol=1e-12)
    _, q, _ = _dense(halted)
    assert all(_on_path(x, path, 1e-7) for x in q[::10])
    assert _on_path(halted.end_q, path, 1e-9)
    assert not halted.sample(halted.duration)[1].any()
    np.testing.assert_allclose(halted.waypoints[-1], halted.end_q)


def test_halt_after_the_end_changes_nothing_and_halting_twice_is_stable():
    traj = time_parameterize(_path(6), VMAX, AMAX, RATIO)
    assert traj.halt(traj.duration + 1.0) is traj
    once = traj.halt(0.4 * traj.duration)
    twice = once.halt(0.4 * traj.duration + 0.01)
    np.testing.assert_allclose(twice.end_q, once.end_q, atol=1e-9)


def test_a_single_waypoint_is_a_motion_of_zero_duration():
    q = np.arange(7) * 0.1
    traj = time_parameterize(q[None, :], VMAX, AMAX, RATIO)
    assert traj.duration == 0.0
    np.testing.assert_allclose(traj.sample(1.0)[0], q)
    assert traj.halt(0.0).duration == 0.0


def test_repeated_waypoints_are_merged():
    p = _path(7, 3)
    traj = time_parameterize(np.vstack([p[0], p[0], p[1], p[1], p[2]]), VMAX, AMAX, RATIO)
    assert len(traj.waypoints) == 3


def test_trajectory_pickles():
    traj = time_parameterize(_path(8), VMAX, AMAX, RATIO).halt(1.0)
    back = pickle.loads(pickle.dumps(traj))
    np.testing.assert_allclose(back.sample(0.7)[0], traj.sample(0.7)[0])
    assert back.duration == traj.duration


@pytest.mark.parametrize(
    "path, ratio, match",
    [
        (np.zeros((0, 7)), 0.3, "path"),
        (np.zeros((2, 6)), 0.3, "path"),
        (np.array([np.zeros(7), np.full(7, np.nan)]), 0.3, "path"),
        (np.zeros((2, 7)), 0.0, "speed_ratio"),
        (np.zeros((2, 7)), 1.5, "speed_ratio"),
    ],
)
def test_bad_input_is_rejected_with_the_reason(path, ratio, match):
    with pytest.raises(InvalidInputError, match=match):
        time_parameterize(path, VMAX, AMAX, ratio)


def test_bad_sample_time_is_rejected():
    traj = time_parameterize(_path(9), VMAX, AMAX, RATIO)
    with pytest.raises(InvalidInputError, match="finite"):
        traj.sample(float("nan"))
    with pytest.raises(InvalidInputError, match="finite"):
        traj.halt(float("inf"))
