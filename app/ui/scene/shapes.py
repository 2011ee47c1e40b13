"""Geometry the 3D scene draws, as plain arrays (no viser here).

Capsule meshes for the person, the plane of a constraint, segments of a
path, and the name mapping from Baxter's joints to the URDF viewer's order.
Kept apart from :mod:`app.ui.scene` so that they can be tested without a
server.
"""

from __future__ import annotations

import re
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from functools import cache
from typing import Protocol, runtime_checkable

import numpy as np
import trimesh

from app.arms import ARM_JOINT_SUFFIXES, ARMS
from app.body.parts import AXES, BODY_PARTS
from app.errors import InvalidInputError, UnknownNameError

OPS = (">", ">=", "<", "<=")
PLANE_HALF_WIDTH = 0.8  # [m] half extent of a constraint plane along its horizontal span
PLANE_HEIGHT = 2.0  # [m] height of a vertical constraint plane, from the floor
PLANE_DEPTH = 1.2  # [m] extent of a horizontal (z) plane along x
YAW_RAY = 0.6  # [m] length of the ray that shows a yaw bound


@dataclass(frozen=True)
class ConstraintShape:
    """What one constraint looks like: a plane (box) or, for yaw, a ray on the floor."""

    label: str
    """Text such as "head.x > 0.9"."""
    centre: np.ndarray
    """(3,) centre of the plane, or start of the yaw ray [m]."""
    dimensions: np.ndarray
    """(3,) box extents [m] (one of them thin); zeros for a yaw ray."""
    ray_end: np.ndarray | None = None
    """(3,) end of the yaw ray [m]; None for planes."""


@runtime_checkable
class ConstraintFields(Protocol):
    """A constraint given as an object with its four fields (a Constraint, a stored row, ...)."""

    @property
    def part(self) -> object: ...
    @property
    def axis(self) -> object: ...
    @property
    def op(self) -> object: ...
    @property
    def bound(self) -> object: ...


_CONSTRAINT_RE = re.compile(r"^\s*(\w+)\.(\w+)\s*(>=|<=|>|<)\s*([-+0-9.eE]+)\s*$")


def parse_constraint(c: object) -> tuple[str, str, str, float]:
    """(part, axis, op, bound) from a tuple, an object with those fields, or text "head.x > 0.9"."""
    if isinstance(c, str):
        m = _CONSTRAINT_RE.match(c)
        if not m:
            raise InvalidInputError(f"constraint text must look like 'head.x > 0.9'; got {c!r}")
        part, axis, op, bound = m.group(1), m.group(2), m.group(3), m.group(4)
    elif isinstance(c, tuple | list) and len(c) == 4:
        part, axis, op, bound = c
    elif isinstance(c, ConstraintFields):  # has the four fields (what isinstance checks of a protocol)
        part, axis, op, bound = c.part, c.axis, c.op, c.bound
    else:
        raise InvalidInputError(f"a constraint is (part, axis, op, bound) or 'head.x > 0.9'; got {c!r}")
    if part not in BODY_PARTS:
        raise UnknownNameError("body part", str(part), BODY_PARTS)
    if axis not in AXES:
        raise UnknownNameError("axis", str(axis), AXES)
    if op not in OPS:
        raise UnknownNameError("constraint operator", str(op), OPS)
    try:
        b = float(bound)
    except (TypeError, ValueError):
        raise InvalidInputError(f"constraint bound must be a number; got {bound!r}") from None
    if not np.isfinite(b):
        raise InvalidInputError(f"constraint bound must be finite; got {bound!r}")
    return str(part), str(axis), str(op), b


def constraint_shape(c: object, anchor: np.ndarray) -> ConstraintShape:
    """The plane ``axis = bound`` spanning the space around ``anchor`` (3,) [m], or a yaw ray."""
    part, axis, op, bound = parse_constraint(c)
    a = np.asarray(anchor, dtype=float)
    unit = "rad" if axis == "yaw" else "m"
    label = f"{part}.{axis} {op} {bound:g} {unit}"
    if axis == "x":
        return ConstraintShape(
            label,
            np.array([bound, a[1], PLANE_HEIGHT / 2]),
            np.array([0.004, 2 * PLANE_HALF_WIDTH, PLANE_HEIGHT]),
        )
    if axis == "y":
        return ConstraintShape(
            label, np.array([a[0], bound, PLANE_HEIGHT / 2]), np.array([PLANE_DEPTH, 0.004, PLANE_HEIGHT])
        )
    if axis == "z":
        return ConstraintShape(
            label, np.array([a[0], a[1], bound]), np.array([PLANE_DEPTH, 2 * PLANE_HALF_WIDTH, 0.004])
        )
    # yaw: at yaw 0 the person looks along -x; the ray shows the bounding heading.
    start = np.array([a[0], a[1], 0.01])
    direction = np.array([-np.cos(bound), -np.sin(bound), 0.0])
    return ConstraintShape(label, start, np.zeros(3), start + YAW_RAY * direction)


@cache
def _unit_sphere() -> trimesh.Trimesh:
    sphere: trimesh.Trimesh = trimesh.creation.icosphere(subdivisions=2, radius=1.0)
    return sphere


def _rotation_z_to(u: np.ndarray) -> np.ndarray:
    """A rotation matrix taking +z to the unit vector u."""
    z = np.array([0.0, 0.0, 1.0])
    v = np.cross(z, u)
    c = float(z @ u)
    if np.linalg.norm(v) < 1e-9:
        return np.eye(3) if c > 0 else np.diag([1.0, -1.0, -1.0])
    vx = np.array([[0, -v[2], v[1]], [v[2], 0, -v[0]], [-v[1], v[0], 0]])
    return np.asarray(np.eye(3) + vx + vx @ vx / (1.0 + c))


def capsules_mesh(p0: np.ndarray, p1: np.ndarray, radius: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """One mesh (vertices (V, 3), faces (F, 3)) of capsules p0[i] -> p1[i] with radius[i] [m].

    Each capsule is a sphere split at its equator, the halves moved to the two ends:
    the sphere's vertices on the +z side go to p1, the others to p0.
    """
    p0, p1 = np.asarray(p0, float).reshape(-1, 3), np.asarray(p1, float).reshape(-1, 3)
    r = np.asarray(radius, float).reshape(-1)
    if not (len(p0) == len(p1) == len(r)) or not np.all(
        np.isfinite(np.concatenate([p0.ravel(), p1.ravel(), r]))
    ):
        raise InvalidInputError(
            f"capsules need matching finite p0, p1 (M, 3) and radius (M,); got {len(p0)}, {len(p1)}, {len(r)}"
        )
    sphere = _unit_sphere()
    sv, sf = np.asarray(sphere.vertices), np.asarray(sphere.faces)
    top = sv[:, 2] > 0
    verts, faces = [], []
    for i in range(len(r)):
        axis = p1[i] - p0[i]
        length = float(np.linalg.norm(axis))
        R = _rotation_z_to(axis / length) if length > 1e-9 else np.eye(3)
        v = sv * r[i]
        v[top, 2] += length
        verts.append(v @ R.T + p0[i])
        faces.append(sf + i * len(sv))
    if not verts:
        return np.zeros((0, 3)), np.zeros((0, 3), dtype=np.uint32)
    return np.vstack(verts), np.vstack(faces).astype(np.uint32)


def capsule_pose(p0: np.ndarray, p1: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(position (3,), rotation (3, 3)) of a capsule drawn from its origin along +z, for p0 -> p1."""
    p0, p1 = np.asarray(p0, float), np.asarray(p1, float)
    axis = p1 - p0
    length = float(np.linalg.norm(axis))
    return p0, (_rotation_z_to(axis / length) if length > 1e-9 else np.eye(3))


def polyline_segments(points: np.ndarray) -> np.ndarray:
    """(N-1, 2, 3) segments joining consecutive points of an (N, 3) polyline."""
    p = np.asarray(points, dtype=float)
    if p.ndim != 2 or p.shape[1] != 3 or not np.all(np.isfinite(p)):
        raise InvalidInputError(f"a path must be (N, 3) finite positions [m]; got shape {p.shape}")
    return np.stack([p[:-1], p[1:]], axis=1)


def joint_values(q: object, full_names: Sequence[str] | None = None) -> dict[str, float]:
    """Joint name -> angle [rad] from per-arm values {"right": (7,)}, {name: angle}, or a full q.

    A full configuration is a (len(full_names),) array in ``full_names`` order
    (pinocchio's, without "universe").
    """
    if isinstance(q, Mapping):
        out: dict[str, float] = {}
        for k, v in q.items():
            if k in ARMS:
                a = np.asarray(v, dtype=float).reshape(-1)
                if a.shape != (7,):
                    raise InvalidInputError(f"{k} arm needs 7 joint angles (s0..w2); got shape {a.shape}")
                out.update({f"{k}_{s}": float(x) for s, x in zip(ARM_JOINT_SUFFIXES, a, strict=True)})
            else:
                out[str(k)] = float(v)
    else:
        a = np.asarray(q, dtype=float).reshape(-1)
        if full_names is None or a.shape != (len(full_names),):
            n = "?" if full_names is None else len(full_names)
            raise InvalidInputError(f"a full configuration needs {n} joint angles; got shape {a.shape}")
        out = {n: float(x) for n, x in zip(full_names, a, strict=True)}
    bad = [k for k, v in out.items() if not np.isfinite(v)]
    if bad:
        raise InvalidInputError(f"joint angles must be finite; not so for {bad}")
    return out


def constraint_label(c: object, active: bool | None = None) -> str:
    """The plane's label: "head.x > 0.90 m · conf 0.75", and "· ignored this round" when inactive."""
    part, axis, op, bound = parse_constraint(c)
    unit = "rad" if axis == "yaw" else "m"
    text = f"{part}.{axis} {op} {bound:.2f} {unit}"
    confidence = getattr(c, "confidence", None)
    if callable(confidence):
        text += f" · conf {confidence():.2f}"
    if active is False:
        text += " · ignored this round"
    return text


def placement_move(
    joints: np.ndarray, placement: tuple[float, float, float]
) -> tuple[np.ndarray, np.ndarray]:
    """(R (3, 3), t (3,)) of the rigid move ``j @ R.T + t`` that stands the torso at placement (x, y)
    facing its yaw."""
    from app.skeleton import JOINT_INDEX, SkeletonFrame
    from app.vision.body_parts import body_state

    j = np.asarray(joints, dtype=float)
    body = body_state(SkeletonFrame(0.0, j))
    dyaw = float(placement[2]) - float(body.user_yaw)
    c, s = np.cos(dyaw), np.sin(dyaw)
    R = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
    torso = j[JOINT_INDEX["torso"]] * np.array([1.0, 1.0, 0.0])
    target = np.array([placement[0], placement[1], 0.0])
    return R, target - R @ torso


def moved_skeleton(joints: np.ndarray, placement: tuple[float, float, float]) -> np.ndarray:
    """(15, 3) joints moved rigidly so that the torso stands at placement (x, y) facing its yaw."""
    R, t = placement_move(joints, placement)
    return np.asarray(np.asarray(joints, dtype=float) @ R.T + t)
