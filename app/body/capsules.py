"""The person as capsules, and capsules (plus wheelchair boxes) as voxels.

A 15-joint skeleton becomes a :class:`CapsuleBody`: a sphere for the head, a
capsule per limb bone, and a few thick capsules for the trunk (the spine
neck -> torso -> pelvis centre, both flanks shoulder -> hip, the shoulder and
the hip lines), all inflated by a safety margin. :func:`voxelize` turns it
into an :class:`OccupancyGrid`: the centres of every voxel whose centre lies
inside a capsule or a box.

Radii are fractions of body height H. They are approximate mean adult
circumferences divided by 2 pi (ANSUR II, 2012, rounded; e.g. head 57 cm,
neck 38 cm, biceps 32 cm, forearm 28 cm, thigh 60 cm, calf 38 cm), over a mean
stature of 1.75 m. The trunk's capsules together cover the chest's width
(~0.26 H at the shoulders) and depth (~0.13 H). This is a coarse,
deliberately slightly generous body for collision checks, not a surface
model. H is estimated from the skeleton's bone lengths with the ratios of
``app.body.person`` (median of several bones, so one bad joint does not
change it), or passed in.

Voxel lattice: voxel centres lie at integer multiples of ``resolution`` in
the grid's frame, so grids built from skeletons and from depth images line up
and can be merged by integer keys.

Solid, not a shell: every voxel inside the body is returned. The UI wants a
solid-looking person, and a coal/octomap octree prunes fully occupied inner
nodes, so the interior costs the collision checker little; ``shell=True``
keeps only voxels with an empty 6-neighbour (about a third of the count)
when a caller wants fewer points.

How it is fast (<= 2 ms at 2 cm): see ``app.body.voxel_columns`` (one z
interval per lattice column and shape, in closed form; intervals merged per
column).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from app.body import person as anthro
from app.body.occupancy import DEFAULT_RESOLUTION, OccupancyGrid
from app.body.person import Placement
from app.body.voxel_columns import Box, box_columns, capsule_columns, fill_columns
from app.errors import InvalidInputError
from app.skeleton import JOINT_INDEX, N_JOINTS

DEFAULT_MARGIN = 0.05  # [m] safety margin added to every radius

# Radii as fractions of body height (see the module docstring).
R_HEAD = 0.052
R_NECK = 0.034
R_SPINE = 0.070
R_FLANK = 0.050
R_SHOULDER_LINE = 0.040
R_HIP_LINE = 0.055
R_UPPER_ARM = 0.029
R_FOREARM = 0.024
R_HAND = 0.028
R_THIGH = 0.050
R_SHANK = 0.034

_PELVIS = "pelvis"  # the midpoint of the hips, not a joint of the 15


def _segments() -> tuple[tuple[str, str, str, float], ...]:
    """(name, from joint, to joint, radius / H) of every capsule."""
    segs = [
        ("head", "head", "head", R_HEAD),
        ("neck", "head", "neck", R_NECK),
        ("chest", "neck", "torso", R_SPINE),
        ("belly", "torso", _PELVIS, R_SPINE),
        ("shoulders", "left_shoulder", "right_shoulder", R_SHOULDER_LINE),
        ("hips", "left_hip", "right_hip", R_HIP_LINE),
    ]
    for side in ("left", "right"):
        segs += [
            (f"{side}_flank", f"{side}_shoulder", f"{side}_hip", R_FLANK),
            (f"{side}_upper_arm", f"{side}_shoulder", f"{side}_elbow", R_UPPER_ARM),
            (f"{side}_forearm", f"{side}_elbow", f"{side}_hand", R_FOREARM),
            (f"{side}_hand", f"{side}_hand", f"{side}_hand", R_HAND),
            (f"{side}_thigh", f"{side}_hip", f"{side}_knee", R_THIGH),
            (f"{side}_shank", f"{side}_knee", f"{side}_foot", R_SHANK),
        ]
    return tuple(segs)


SEGMENTS = _segments()
CAPSULE_NAMES: tuple[str, ...] = tuple(s[0] for s in SEGMENTS)

# Bone -> fraction of height, for estimating H from a skeleton (app.body.person ratios).
_HEIGHT_BONES = (
    ("left_shoulder", "right_shoulder", 2 * anthro.SHOULDER_HALF_WIDTH),
    ("left_shoulder", "left_elbow", anthro.UPPER_ARM),
    ("right_shoulder", "right_elbow", anthro.UPPER_ARM),
    ("left_hip", "left_knee", anthro.THIGH),
    ("right_hip", "right_knee", anthro.THIGH),
    ("left_knee", "left_foot", anthro.SHANK),
    ("right_knee", "right_foot", anthro.SHANK),
    ("neck", _PELVIS, anthro.NECK - anthro.HIP),
)


@dataclass(frozen=True)
class CapsuleBody:
    """Capsules p0 -> p1 of radius ``radius``; a sphere where p0 == p1."""

    p0: np.ndarray
    """(M, 3) start points [m]."""
    p1: np.ndarray
    """(M, 3) end points [m]."""
    radius: np.ndarray
    """(M,) radii [m], the safety margin included."""
    names: tuple[str, ...] = CAPSULE_NAMES
    """Name of each capsule, e.g. "head", "left_forearm"."""
    height_m: float = float("nan")
    """Body height [m] the radii were scaled with."""

    def __post_init__(self) -> None:
        p0 = np.array(self.p0, dtype=float)
        p1 = np.array(self.p1, dtype=float)
        r = np.array(self.radius, dtype=float)
        m = r.shape[0] if r.ndim == 1 else -1
        if p0.shape != (m, 3) or p1.shape != (m, 3) or len(self.names) != m:
            raise InvalidInputError(
                f"capsules need p0, p1 of shape (M, 3), radius (M,) and M names; got "
                f"{p0.shape}, {p1.shape}, {r.shape}, {len(self.names)} names"
            )
        if not (np.all(np.isfinite(p0)) and np.all(np.isfinite(p1)) and np.all(np.isfinite(r))):
            raise InvalidInputError("capsule end points and radii must be finite")
        if np.any(r <= 0):
            raise InvalidInputError(f"capsule radii must be positive; got {r.min()!r}")
        for name, a in (("p0", p0), ("p1", p1), ("radius", r)):
            a.setflags(write=False)
            object.__setattr__(self, name, a)
        object.__setattr__(self, "names", tuple(self.names))

    def __len__(self) -> int:
        return int(self.radius.shape[0])

    def distance(self, points: np.ndarray) -> np.ndarray:
        """(N,) signed distance [m] from each point to the body's surface (< 0 inside)."""
        pts = np.asarray(points, dtype=float).reshape(-1, 3)
        u = self.p1 - self.p0  # (M, 3)
        L2 = np.maximum(np.einsum("mi,mi->m", u, u), 1e-12)
        d = pts[:, None, :] - self.p0[None, :, :]  # (N, M, 3)
        t = np.clip(np.einsum("nmi,mi->nm", d, u) / L2, 0.0, 1.0)
        closest = d - t[:, :, None] * u[None, :, :]
        dist = np.sqrt(np.einsum("nmi,nmi->nm", closest, closest)) - self.radius[None, :]
        return np.asarray(dist.min(axis=1))


def estimate_height(joints: np.ndarray) -> float:
    """Body height [m] from bone lengths: the median of several estimates, clamped."""
    j = _with_pelvis(np.asarray(joints, dtype=float))
    est = [np.linalg.norm(j[_ix(a)] - j[_ix(b)]) / frac for a, b, frac in _HEIGHT_BONES]
    return float(np.clip(np.median(est), anthro.MIN_HEIGHT, anthro.MAX_HEIGHT))


def capsule_body(
    joints: np.ndarray, margin: float = DEFAULT_MARGIN, height_m: float | None = None
) -> CapsuleBody:
    """The capsule body of a (15, 3) skeleton [m], every radius grown by ``margin`` [m].

    ``height_m`` scales the radii; by default it is estimated from the bones.
    """
    j = np.asarray(joints, dtype=float)
    if j.shape != (N_JOINTS, 3) or not np.all(np.isfinite(j)):
        raise InvalidInputError(f"capsule_body needs (15, 3) finite joints [m]; got shape {j.shape}")
    if not (np.isfinite(margin) and 0.0 <= margin <= 0.5):
        raise InvalidInputError(f"safety margin must be in [0, 0.5] m; got {margin!r}")
    H = estimate_height(j) if height_m is None else float(height_m)
    if not (np.isfinite(H) and H > 0):
        raise InvalidInputError(f"body height must be positive; got {height_m!r}")
    jp = _with_pelvis(j)
    a = np.array([_ix(s[1]) for s in SEGMENTS])
    b = np.array([_ix(s[2]) for s in SEGMENTS])
    r = np.array([s[3] for s in SEGMENTS]) * H + margin
    return CapsuleBody(jp[a], jp[b], r, CAPSULE_NAMES, H)


def voxelize(
    body: CapsuleBody | None,
    resolution: float = DEFAULT_RESOLUTION,
    boxes: Sequence[Box] = (),
    box_frame: Placement | None = None,
    box_margin: float = 0.0,
    shell: bool = False,
) -> OccupancyGrid:
    """Voxel centres inside any capsule of ``body`` or any box, in world.

    ``boxes`` are axis-aligned in their frame; ``box_frame`` places them in
    world (e.g. ``wheelchair().boxes`` with the person's placement), else
    they are in world. ``box_margin`` [m] grows every half extent.
    ``shell`` keeps only voxels with an empty face neighbour.
    """
    if not (np.isfinite(resolution) and 0.001 <= resolution <= 0.5):
        raise InvalidInputError(f"voxel resolution must be in [0.001, 0.5] m; got {resolution!r}")
    cols = []
    if body is not None and len(body):
        cols.append(capsule_columns(body.p0, body.p1, body.radius, resolution))
    if boxes:
        cols.append(box_columns(boxes, resolution, box_frame, box_margin))
    cols = [c for c in cols if c[0].size]
    if not cols:
        return OccupancyGrid(np.zeros((0, 3)), resolution)
    ix, iy, lo, hi = (np.concatenate(v) for v in zip(*cols, strict=True))
    return OccupancyGrid(fill_columns(ix, iy, lo, hi, shell, resolution), resolution)


def skeleton_grid(
    joints: np.ndarray,
    resolution: float = DEFAULT_RESOLUTION,
    margin: float = DEFAULT_MARGIN,
    boxes: Sequence[Box] = (),
    box_frame: Placement | None = None,
) -> OccupancyGrid:
    """Occupancy grid of a world skeleton (15, 3) plus boxes, all grown by ``margin``."""
    return voxelize(capsule_body(joints, margin), resolution, boxes, box_frame, box_margin=margin)


def _ix(name: str) -> int:
    return N_JOINTS if name == _PELVIS else JOINT_INDEX[name]


def _with_pelvis(j: np.ndarray) -> np.ndarray:
    """Joints with the hip midpoint appended as row 15."""
    pelvis = 0.5 * (j[JOINT_INDEX["left_hip"]] + j[JOINT_INDEX["right_hip"]])
    return np.vstack([j, pelvis])
