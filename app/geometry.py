"""Rigid transforms and quaternions, in the paper's convention.

Conventions (DESIGN section 2):
- quaternions are ``(qx, qy, qz, qw)`` everywhere in the core, files and the
  database; only the UI converts to viser's ``wxyz``;
- transforms are named by their frames: ``T_world_base`` maps points in the
  base frame to the world frame;
- metres and radians.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from app.errors import InvalidInputError


def _readonly(a: np.ndarray) -> np.ndarray:
    a = np.array(a, dtype=float)
    a.setflags(write=False)
    return a


def quat_normalize(q: np.ndarray) -> np.ndarray:
    """Unit quaternion (qx, qy, qz, qw); raises on a zero or non-finite one."""
    q = np.asarray(q, dtype=float)
    n = math.sqrt(float(q @ q)) if q.shape == (4,) else math.nan  # (np.linalg.norm: 3x slower)
    if not (math.isfinite(n) and n >= 1e-9):
        raise InvalidInputError(f"quaternion must be 4 finite numbers, not all zero; got {q!r}")
    return q / n


def quat_to_matrix(q: np.ndarray) -> np.ndarray:
    """3x3 rotation matrix of a quaternion (qx, qy, qz, qw)."""
    x, y, z, w = quat_normalize(q)
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
            [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
            [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
        ]
    )


def matrix_to_quat(R: np.ndarray) -> np.ndarray:
    """Quaternion (qx, qy, qz, qw) of a rotation matrix, with qw >= 0."""
    R = np.asarray(R, dtype=float)
    tr = R[0, 0] + R[1, 1] + R[2, 2]
    if tr > 0:
        s = 2.0 * np.sqrt(tr + 1.0)
        q = np.array([(R[2, 1] - R[1, 2]) / s, (R[0, 2] - R[2, 0]) / s, (R[1, 0] - R[0, 1]) / s, 0.25 * s])
    elif R[0, 0] > R[1, 1] and R[0, 0] > R[2, 2]:
        s = 2.0 * np.sqrt(1.0 + R[0, 0] - R[1, 1] - R[2, 2])
        q = np.array([0.25 * s, (R[0, 1] + R[1, 0]) / s, (R[0, 2] + R[2, 0]) / s, (R[2, 1] - R[1, 2]) / s])
    elif R[1, 1] > R[2, 2]:
        s = 2.0 * np.sqrt(1.0 + R[1, 1] - R[0, 0] - R[2, 2])
        q = np.array([(R[0, 1] + R[1, 0]) / s, 0.25 * s, (R[1, 2] + R[2, 1]) / s, (R[0, 2] - R[2, 0]) / s])
    else:
        s = 2.0 * np.sqrt(1.0 + R[2, 2] - R[0, 0] - R[1, 1])
        q = np.array([(R[0, 2] + R[2, 0]) / s, (R[1, 2] + R[2, 1]) / s, 0.25 * s, (R[1, 0] - R[0, 1]) / s])
    q = np.asarray(q / np.linalg.norm(q))
    return -q if q[3] < 0 else q


def quat_multiply(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Hamilton product a * b of quaternions (qx, qy, qz, qw)."""
    ax, ay, az, aw = a
    bx, by, bz, bw = b
    return np.array(
        [
            aw * bx + ax * bw + ay * bz - az * by,
            aw * by - ax * bz + ay * bw + az * bx,
            aw * bz + ax * by - ay * bx + az * bw,
            aw * bw - ax * bx - ay * by - az * bz,
        ]
    )


def quat_angle(a: np.ndarray, b: np.ndarray) -> float:
    """Rotation angle [rad] between two orientations, in [0, pi]; q and -q are equal."""
    d = abs(float(np.dot(quat_normalize(a), quat_normalize(b))))
    return 2.0 * float(np.arccos(min(1.0, d)))


def quat_align_sign(q: np.ndarray, reference: np.ndarray) -> np.ndarray:
    """q or -q, whichever is closer component-wise to ``reference`` (q == -q)."""
    q = np.asarray(q, dtype=float)
    return -q if float(np.dot(q, reference)) < 0 else q


def quat_from_axis_angle(axis: np.ndarray, angle: float) -> np.ndarray:
    axis = np.asarray(axis, dtype=float)
    axis = axis / np.linalg.norm(axis)
    s = np.sin(angle / 2.0)
    return np.array([axis[0] * s, axis[1] * s, axis[2] * s, np.cos(angle / 2.0)])


def quat_from_yaw(yaw: float) -> np.ndarray:
    """Rotation of ``yaw`` [rad] about world +z."""
    return np.array([0.0, 0.0, np.sin(yaw / 2.0), np.cos(yaw / 2.0)])


def yaw_of_matrix(R: np.ndarray) -> float:
    """Heading [rad] of a frame's x axis projected on the floor, about +z."""
    return float(np.arctan2(R[1, 0], R[0, 0]))


def pose_tolerance(values: object, what: str) -> np.ndarray:
    """A read-only (7,) tolerance on a pose: x, y, z [m] and qx, qy, qz, qw, each positive and finite.

    ``what`` names the tolerance in the error ("goal tolerance", "expectation tolerance").
    """
    try:
        tol = np.array(values, dtype=float)
    except (TypeError, ValueError):  # not numbers at all
        tol = np.zeros(0)
    if tol.shape != (7,) or not np.all(np.isfinite(tol)) or np.any(tol <= 0):
        valid = "7 positive finite numbers (x y z [m], qx qy qz qw)"
        raise InvalidInputError(f"{what} must be {valid}; got {values!r}")
    tol.setflags(write=False)
    return tol


def wrap_angle(a: float) -> float:
    """Angle wrapped to (-pi, pi]."""
    return float(np.pi - (np.pi - a) % (2 * np.pi))  # -pi and 3 pi both give pi


def rot_z(yaw: float) -> np.ndarray:
    c, s = np.cos(yaw), np.sin(yaw)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


@dataclass(frozen=True)
class Pose:
    """A rigid pose: position [m] and orientation (qx, qy, qz, qw).

    As a transform ``T_a_b`` it maps points in frame b to frame a.
    """

    position: np.ndarray = field(default_factory=lambda: np.zeros(3))
    """(3,) position [m]."""
    quat: np.ndarray = field(default_factory=lambda: np.array([0.0, 0.0, 0.0, 1.0]))
    """(4,) orientation (qx, qy, qz, qw), unit norm."""

    def __post_init__(self) -> None:
        p = np.asarray(self.position, dtype=float)
        if p.shape != (3,) or not np.isfinite(p).all():
            raise InvalidInputError(f"pose position must be 3 finite numbers; got {self.position!r}")
        object.__setattr__(self, "position", _readonly(p))
        object.__setattr__(self, "quat", _readonly(quat_normalize(self.quat)))

    @staticmethod
    def computed(position: np.ndarray, quat: np.ndarray) -> Pose:
        """A pose from values the caller computed (finite position, unit quaternion): copied, not checked.

        For hot paths (an IK answer); input from outside goes through the checking constructor.
        """
        pose = object.__new__(Pose)
        object.__setattr__(pose, "position", _readonly(position))
        object.__setattr__(pose, "quat", _readonly(quat))
        return pose

    @staticmethod
    def from_matrix(T: np.ndarray) -> Pose:
        T = np.asarray(T, dtype=float)
        return Pose(T[:3, 3], matrix_to_quat(T[:3, :3]))

    @staticmethod
    def from_rotation(R: np.ndarray, p: np.ndarray) -> Pose:
        return Pose(p, matrix_to_quat(R))

    @property
    def rotation(self) -> np.ndarray:
        return quat_to_matrix(self.quat)

    def as_matrix(self) -> np.ndarray:
        T = np.eye(4)
        T[:3, :3] = self.rotation
        T[:3, 3] = self.position
        return T

    def compose(self, other: Pose) -> Pose:
        """self * other: T_a_b.compose(T_b_c) = T_a_c."""
        return Pose(self.position + self.rotation @ other.position, quat_multiply(self.quat, other.quat))

    def inverse(self) -> Pose:
        R = self.rotation
        q = self.quat
        return Pose(-R.T @ self.position, np.array([-q[0], -q[1], -q[2], q[3]]))

    def transform_points(self, pts: np.ndarray) -> np.ndarray:
        """Map (N, 3) points from this pose's child frame to its parent frame."""
        pts = np.asarray(pts, dtype=float)
        return np.asarray(pts @ self.rotation.T + self.position)

    def as_list(self) -> list[float]:
        """[x, y, z, qx, qy, qz, qw], the paper's P_i without tolerances."""
        return [*map(float, self.position), *map(float, self.quat)]
