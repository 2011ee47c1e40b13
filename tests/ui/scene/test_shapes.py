"""Scene geometry as plain arrays: constraint planes, capsules, paths, joint name mapping."""

from __future__ import annotations

import numpy as np
import pytest

from app.errors import InvalidInputError, UnknownNameError
from app.ui.scene.shapes import (
    capsules_mesh,
    constraint_shape,
    joint_values,
    parse_constraint,
    polyline_segments,
)


@pytest.mark.parametrize(
    "c",
    ["head.x > 0.9", ("head", "x", ">", 0.9), ["head", "x", ">", "0.9"]],
)
def test_constraints_parse_from_text_tuples_and_lists(c):
    assert parse_constraint(c) == ("head", "x", ">", 0.9)


def test_constraints_parse_from_objects_with_fields():
    class C:
        part, axis, op, bound = "torso", "yaw", "<=", -0.5

    assert parse_constraint(C()) == ("torso", "yaw", "<=", -0.5)


@pytest.mark.parametrize(
    ("c", "error", "hint"),
    [
        ("head.x >> 0.9", InvalidInputError, "head.x > 0.9"),
        (("nose", "x", ">", 0.9), UnknownNameError, "head"),
        (("head", "w", ">", 0.9), UnknownNameError, "yaw"),
        (("head", "x", "!=", 0.9), UnknownNameError, ">="),
        (("head", "x", ">", "far"), InvalidInputError, "number"),
        (("head", "x", ">", float("nan")), InvalidInputError, "finite"),
        (42, InvalidInputError, "part, axis, op, bound"),
    ],
)
def test_bad_constraints_say_what_is_valid(c, error, hint):
    with pytest.raises(error, match=hint):
        parse_constraint(c)


def test_x_constraint_is_a_vertical_plane_at_the_bound_around_the_person():
    s = constraint_shape("head.x > 0.9", anchor=np.array([0.7, 0.1, 1.6]))
    assert s.ray_end is None and s.label == "head.x > 0.9 m"
    assert s.centre[0] == pytest.approx(0.9) and s.centre[1] == pytest.approx(0.1)
    assert s.dimensions[0] < 0.01 and s.dimensions[1] > 1.0 and s.dimensions[2] > 1.5  # thin in x


def test_y_and_z_constraints_are_planes_across_their_axis():
    y = constraint_shape(("head", "y", ">", -0.2), np.array([0.7, 0.0, 1.6]))
    assert y.centre[1] == pytest.approx(-0.2) and y.dimensions[1] < 0.01
    z = constraint_shape(("head", "z", "<", 1.2), np.array([0.7, 0.0, 1.6]))
    assert z.centre[2] == pytest.approx(1.2) and z.dimensions[2] < 0.01


def test_yaw_constraint_is_a_ray_along_the_bounding_heading():
    s = constraint_shape(("torso", "yaw", "<", 0.0), np.array([0.7, 0.0, 1.0]))
    d = s.ray_end - s.centre
    assert d[0] < 0 and abs(d[1]) < 1e-9  # yaw 0: facing the robot, along -x
    s = constraint_shape(("torso", "yaw", "<", np.pi / 2), np.array([0.7, 0.0, 1.0]))
    d = s.ray_end - s.centre
    assert d[1] < 0 and abs(d[0]) < 1e-9  # turned left (+yaw) faces -y


def test_capsule_mesh_covers_the_segment_and_stays_within_the_radius():
    # a capsule along z and a sphere
    p0, p1 = np.array([[0.0, 0, 0], [1, 1, 1]]), np.array([[0.0, 0, 0.5], [1, 1, 1]])
    r = np.array([0.1, 0.05])
    v, f = capsules_mesh(p0, p1, r)
    assert f.max() < len(v) and f.shape[1] == 3
    first = v[: len(v) // 2]
    assert first[:, 2].min() == pytest.approx(-0.1, abs=1e-6)
    assert first[:, 2].max() == pytest.approx(0.6, abs=1e-6)
    assert np.all(np.linalg.norm(first[:, :2], axis=1) <= 0.1 + 1e-9)
    assert np.allclose(np.linalg.norm(v[len(v) // 2 :] - 1.0, axis=1), 0.05)


def test_capsule_mesh_refuses_mismatched_input():
    with pytest.raises(InvalidInputError, match="matching"):
        capsules_mesh(np.zeros((2, 3)), np.zeros((1, 3)), np.ones(2))
    v, f = capsules_mesh(np.zeros((0, 3)), np.zeros((0, 3)), np.zeros(0))
    assert len(v) == 0 and len(f) == 0


def test_polyline_segments_join_consecutive_points():
    seg = polyline_segments(np.array([[0.0, 0, 0], [1, 0, 0], [1, 1, 0]]))
    assert seg.shape == (2, 2, 3) and np.allclose(seg[1], [[1, 0, 0], [1, 1, 0]])
    with pytest.raises(InvalidInputError, match="path"):
        polyline_segments(np.zeros((3, 2)))


def test_joint_values_by_arm_by_name_and_full_configuration():
    v = joint_values({"right": np.arange(7.0)})
    assert v["right_s0"] == 0.0 and v["right_w2"] == 6.0
    assert joint_values({"head_pan": 0.3}) == {"head_pan": 0.3}
    assert joint_values(np.array([0.1, 0.2]), ["a", "b"]) == {"a": 0.1, "b": 0.2}


@pytest.mark.parametrize(
    ("q", "names", "hint"),
    [
        ({"right": [0.0] * 6}, None, "7 joint angles"),
        (np.zeros(3), ["a", "b"], "2 joint angles"),
        (np.zeros(3), None, "full configuration"),
        ({"right_s0": float("inf")}, None, "finite"),
    ],
)
def test_bad_joint_values_are_refused(q, names, hint):
    with pytest.raises(InvalidInputError, match=hint):
        joint_values(q, names)
