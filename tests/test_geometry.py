"""Quaternion and rotation conversions (qx, qy, qz, qw) checked against pinocchio's own.

A wrong sign or order here would put every goal, body part and constraint in
the wrong place: the properties below are checked on random rotations.
"""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from app.errors import InvalidInputError
from app.geometry import (
    Pose,
    matrix_to_quat,
    quat_align_sign,
    quat_angle,
    quat_from_axis_angle,
    quat_from_yaw,
    quat_multiply,
    quat_normalize,
    quat_to_matrix,
    rot_z,
    wrap_angle,
    yaw_of_matrix,
)

finite = st.floats(-1.0, 1.0, allow_nan=False, allow_infinity=False)
quats = st.tuples(finite, finite, finite, finite).filter(lambda q: sum(c * c for c in q) > 1e-3).map(np.array)
positions = st.tuples(*(st.floats(-3, 3, allow_nan=False),) * 3).map(np.array)
angles = st.floats(-4 * math.pi, 4 * math.pi, allow_nan=False)


def _pin_quat(q: np.ndarray) -> pin.Quaternion:
    x, y, z, w = quat_normalize(q)
    return pin.Quaternion(w, x, y, z)  # pinocchio's constructor takes w first


@settings(max_examples=200, deadline=None)
@given(quats)
def test_matrix_equals_pinocchios(q):
    assert np.allclose(quat_to_matrix(q), _pin_quat(q).toRotationMatrix(), atol=1e-12)


@settings(max_examples=200, deadline=None)
@given(quats)
def test_matrix_to_quat_round_trips_with_qw_non_negative(q):
    back = matrix_to_quat(quat_to_matrix(q))
    assert back[3] >= 0
    assert np.allclose(quat_to_matrix(back), quat_to_matrix(q), atol=1e-10)
    assert quat_angle(back, q) < 1e-6


@settings(max_examples=200, deadline=None)
@given(quats, quats)
def test_product_composes_rotations_as_pinocchio_does(a, b):
    ours = quat_to_matrix(quat_multiply(quat_normalize(a), quat_normalize(b)))
    theirs = (_pin_quat(a) * _pin_quat(b)).toRotationMatrix()
    assert np.allclose(ours, theirs, atol=1e-10)


@settings(max_examples=100, deadline=None)
@given(st.tuples(finite, finite, finite).filter(lambda v: sum(c * c for c in v) > 1e-3).map(np.array), angles)
def test_axis_angle_equals_pinocchios_exp(axis, angle):
    unit = axis / np.linalg.norm(axis)
    assert np.allclose(quat_to_matrix(quat_from_axis_angle(axis, angle)), pin.exp3(unit * angle), atol=1e-10)


@settings(max_examples=100, deadline=None)
@given(quats, quats)
def test_angle_between_orientations_is_pinocchios_log_norm_and_ignores_sign(a, b):
    Ra, Rb = quat_to_matrix(a), quat_to_matrix(b)
    expected = float(np.linalg.norm(pin.log3(Ra.T @ Rb)))
    assert quat_angle(a, b) == pytest.approx(expected, abs=1e-6)
    assert quat_angle(a, -np.asarray(b)) == pytest.approx(quat_angle(a, b), abs=1e-12)  # q == -q


@settings(max_examples=100, deadline=None)
@given(angles)
def test_yaw_helpers_agree(yaw):
    assert np.allclose(quat_to_matrix(quat_from_yaw(yaw)), rot_z(yaw), atol=1e-12)
    assert wrap_angle(yaw_of_matrix(rot_z(yaw)) - yaw) == pytest.approx(0.0, abs=1e-9)
    w = wrap_angle(yaw)
    assert -math.pi < w <= math.pi and math.isclose(math.cos(w), math.cos(yaw), abs_tol=1e-9)


def test_wrap_keeps_pi_and_maps_minus_pi_to_pi():
    assert wrap_angle(math.pi) == math.pi
    assert wrap_angle(-math.pi) == pytest.approx(math.pi)


def test_align_sign_picks_the_nearer_of_q_and_minus_q():
    q = quat_normalize(np.array([0.1, 0.2, 0.3, 0.9]))
    assert np.allclose(quat_align_sign(-q, q), q)
    assert np.allclose(quat_align_sign(q, q), q)


@settings(max_examples=100, deadline=None)
@given(positions, quats, positions, quats, positions)
def test_pose_composition_and_inverse_match_pinocchios_se3(p1, q1, p2, q2, point):
    a, b = Pose(p1, q1), Pose(p2, q2)
    A = pin.SE3(quat_to_matrix(q1), p1)
    B = pin.SE3(quat_to_matrix(q2), p2)
    assert np.allclose(a.compose(b).as_matrix(), (A * B).homogeneous, atol=1e-9)
    assert np.allclose(a.inverse().as_matrix(), A.inverse().homogeneous, atol=1e-9)
    assert np.allclose(a.transform_points(point[None])[0], A.act(point), atol=1e-9)
    assert np.allclose(Pose.from_matrix(a.as_matrix()).as_matrix(), a.as_matrix(), atol=1e-9)


@pytest.mark.parametrize("bad", [[0, 0, 0, 0], [np.nan, 0, 0, 1], [1, 0, 0], [np.inf, 0, 0, 0]])
def test_bad_quaternions_are_refused(bad):
    with pytest.raises(InvalidInputError, match="quaternion must be 4 finite numbers"):
        quat_normalize(np.array(bad, dtype=float))


def test_bad_positions_are_refused_and_poses_are_read_only():
    with pytest.raises(InvalidInputError, match="position must be 3 finite numbers"):
        Pose(np.array([0.0, np.nan, 0.0]))
    p = Pose(np.zeros(3))
    with pytest.raises(ValueError):
        p.position[0] = 1.0


@pytest.mark.parametrize("bad", [[0.05] * 6, [0.05] * 6 + [0.0], [0.05] * 6 + [float("nan")], "wide", None])
def test_a_pose_tolerance_that_is_not_seven_positive_numbers_names_what_is_valid(bad):
    from app.errors import InvalidInputError
    from app.geometry import pose_tolerance

    with pytest.raises(InvalidInputError, match=r"goal tolerance must be 7 positive finite numbers \(x y z"):
        pose_tolerance(bad, "goal tolerance")
    tol = pose_tolerance([0.05] * 7, "goal tolerance")
    assert tol.shape == (7,) and not tol.flags.writeable
