"""Dense re-check: both step bounds hold, thin obstacles are found, no segment is checked twice."""

from __future__ import annotations

import numpy as np
import pytest

from app.planning.recheck import (
    RecheckSettings,
    SegmentChecker,
    coarse_to_fine,
    dense_recheck,
    gripper_position_fn,
    segment_samples,
)
from app.robot.model import default_baxter

LEVER = np.array([1.0, 0.8, 0.6, 0.4, 0.2, 0.1, 0.05])  # [m/rad] a made-up "arm": gripper moves more per rad


def gripper(q: np.ndarray) -> np.ndarray:
    """A smooth fake forward kinematics [m]."""
    return np.array([np.sum(LEVER * np.sin(q)), np.sum(LEVER * np.cos(q)), 0.0])


def test_samples_meet_joint_and_gripper_bounds():
    s = RecheckSettings()
    qa, qb = np.zeros(7), np.array([0.5, -0.3, 0.2, 0.1, 2.0, 0.0, 0.0])
    Q = segment_samples(qa, qb, gripper, s)
    np.testing.assert_allclose(Q[0], qa)
    np.testing.assert_allclose(Q[-1], qb)
    assert np.max(np.abs(np.diff(Q, axis=0))) <= s.max_step_rad + 1e-12
    P = np.array([gripper(q) for q in Q])
    assert np.max(np.linalg.norm(np.diff(P, axis=0), axis=1)) <= s.max_gripper_step_m + 1e-12


def test_gripper_bound_refines_beyond_the_joint_bound():
    # a move of the first joint only: 0.01 rad steps would move the gripper ~1 cm; a 3 m lever needs more
    s = RecheckSettings(max_step_rad=0.01, max_gripper_step_m=0.01)

    def long_arm(q):
        return 3.0 * np.array([np.cos(q[0]), np.sin(q[0]), 0.0])

    Q = segment_samples(np.zeros(7), np.r_[1.0, np.zeros(6)], long_arm, s)
    assert len(Q) - 1 >= 300  # 3 m * 1 rad / 1 cm


@pytest.mark.parametrize("n", [1, 2, 7, 16, 33])
def test_coarse_to_fine_visits_every_sample_once(n):
    order = coarse_to_fine(n)
    assert sorted(order.tolist()) == list(range(n + 1))
    assert order[0] == 0 and order[1] == n


def test_a_thin_obstacle_between_coarse_samples_is_found():
    # invalid only in a 0.012 rad band of joint 0: a 0.03 rad planner step could skip it
    def valid(q):
        return not (0.300 < q[0] < 0.312)

    path = np.array([np.zeros(7), np.r_[0.6, np.zeros(6)], np.r_[0.6, 0.5, np.zeros(5)]])
    r = dense_recheck(path, valid, gripper)
    assert not r.ok and r.bad_segment == 0 and 0.300 < r.bad_q[0] < 0.312
    assert dense_recheck(path[1:], valid, gripper).ok


def test_segment_checker_reuses_checked_segments():
    calls = []

    def valid(q):
        calls.append(q)
        return True

    seg = SegmentChecker(valid, gripper, RecheckSettings())
    a, b, c = np.zeros(7), np.full(7, 0.2), np.full(7, 0.4)
    assert seg.segment_free(a, b)
    n = len(calls)
    r = seg.recheck(np.array([a, b, c]))
    assert r.ok and seg.reused == 1  # a->b from before, b->c checked now
    assert len(calls) > n and r.checks == len(calls) - n
    n = len(calls)
    assert seg.segment_free(c, b) and len(calls) == n and seg.reused == 2  # the reverse is the same segment


def test_single_waypoint_path_is_checked_alone():
    assert not dense_recheck(np.zeros((1, 7)), lambda q: False, gripper).ok
    assert dense_recheck(np.zeros((1, 7)), lambda q: True, gripper).ok


def test_batch_gripper_positions_equal_pinocchios_one_by_one():
    """The dense check's batch forward kinematics must put the gripper exactly where pinocchio does."""
    for arm_name in ("right", "left"):
        arm = default_baxter().arm(arm_name)
        fk = gripper_position_fn(arm)
        Q = np.random.default_rng(5).uniform(arm.lower, arm.upper, (50, 7))
        np.testing.assert_allclose(fk.many(Q), np.array([fk(q) for q in Q]), atol=1e-12)
        pose = arm.gripper_se3(Q[0])  # world frame: the base's placement apart, the same point
        base = arm.T_world_base
        np.testing.assert_allclose(base.transform_points(fk(Q[0])[None])[0], pose.translation, atol=1e-9)
