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

How it is fast (<= 2 ms at 2 cm): a capsule is convex, so each vertical
column of the lattice meets it in one z interval, computed in closed form per
(x, y) column (2D work per capsule, no 3D distance field). The intervals of
all capsules and boxes are added into a dense difference array along z
(``np.bincount``); a cumulative sum along z marks the covered voxels, which
also merges overlaps without a sort.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from app.body import person as anthro
from app.body.occupancy import DEFAULT_RESOLUTION, OccupancyGrid
from app.body.person import Placement
from app.errors import InvalidInputError
from app.skeleton import JOINT_INDEX, N_JOINTS

Box = tuple[Sequence[float], Sequence[float]]
"""(centre (3,), half extents (3,)) [m] of an axis-aligned box in its frame."""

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
        return dist.min(axis=1)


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
        cols.append(_capsule_columns(body, resolution))
    if boxes:
        cols.append(_box_columns(boxes, resolution, box_frame, box_margin))
    cols = [c for c in cols if c[0].size]
    if not cols:
        return OccupancyGrid(np.zeros((0, 3)), resolution)
    ix, iy, lo, hi = (np.concatenate(v) for v in zip(*cols, strict=True))
    return OccupancyGrid(_fill(ix, iy, lo, hi, shell) * resolution, resolution)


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


def _capsule_columns(body: CapsuleBody, res: float) -> tuple[np.ndarray, ...]:
    """Per (x, y) lattice column crossing a capsule: (ix, iy, z index lo, z index hi).

    All capsules at once: the columns of every capsule's (x, y) bounding box
    are laid end to end, each carrying its capsule's end points and radius.
    """
    a, b, r = body.p0, body.p1, body.radius
    kx0 = np.ceil((np.minimum(a[:, 0], b[:, 0]) - r) / res).astype(np.int64)
    kx1 = np.floor((np.maximum(a[:, 0], b[:, 0]) + r) / res).astype(np.int64)
    ky0 = np.ceil((np.minimum(a[:, 1], b[:, 1]) - r) / res).astype(np.int64)
    ky1 = np.floor((np.maximum(a[:, 1], b[:, 1]) + r) / res).astype(np.int64)
    nx, ny = np.maximum(kx1 - kx0 + 1, 0), np.maximum(ky1 - ky0 + 1, 0)
    counts = nx * ny
    cap = np.repeat(np.arange(len(r)), counts)
    local = np.arange(cap.size) - np.repeat(np.cumsum(counts) - counts, counts)
    ix = kx0[cap] + local // ny[cap]
    iy = ky0[cap] + local % ny[cap]
    zlo, zhi = _capsule_z_interval(ix * res, iy * res, cap, body)
    klo, khi = np.ceil(zlo / res), np.floor(zhi / res)
    keep = khi >= klo
    return ix[keep], iy[keep], klo[keep].astype(np.int64), khi[keep].astype(np.int64)


def _capsule_z_interval(
    x: np.ndarray, y: np.ndarray, cap: np.ndarray, body: CapsuleBody
) -> tuple[np.ndarray, np.ndarray]:
    """z range [m] where the vertical line (x, y) is inside capsule ``cap`` (lo > hi if it misses).

    Per element: (N,) x, y and capsule index. The capsule is the union of
    two end spheres and a cylinder part; being convex, its cut with a line is
    one interval: the hull of the three cuts. Per-capsule constants are
    computed once per capsule, then spread to the columns.
    """
    a, b, radius = body.p0, body.p1, body.radius
    v = b - a
    length = np.sqrt(np.einsum("ni,ni->n", v, v))
    u = v / np.maximum(length, 1e-9)[:, None]
    tilted = np.abs(u[:, 2]) > 1e-9
    uz = np.where(tilted, u[:, 2], 1.0)
    A = np.maximum(1.0 - u[:, 2] ** 2, 1e-12)
    r2 = (radius * radius)[cap]
    az, bz = a[cap, 2], b[cap, 2]
    dx, dy = x - a[cap, 0], y - a[cap, 1]
    q = dx * dx + dy * dy
    # the end spheres
    sa = np.sqrt(np.maximum(r2 - q, 0.0))
    hit_a = q <= r2
    lo = np.where(hit_a, az - sa, np.inf)
    hi = np.where(hit_a, az + sa, -np.inf)
    ex, ey = x - b[cap, 0], y - b[cap, 1]
    qb = ex * ex + ey * ey
    sb = np.sqrt(np.maximum(r2 - qb, 0.0))
    hit_b = qb <= r2
    lo = np.where(hit_b, np.minimum(lo, bz - sb), lo)
    hi = np.where(hit_b, np.maximum(hi, bz + sb), hi)
    # the side: line point (x, y, a_z + w) at perpendicular distance^2 <= r^2, A w^2 + B w + C <= 0 ...
    h = dx * u[cap, 0] + dy * u[cap, 1]
    Ac, uzc = A[cap], u[cap, 2]
    B = -2.0 * h * uzc
    disc = B * B - 4.0 * Ac * (q - h * h - r2)
    sq = np.sqrt(np.maximum(disc, 0.0))
    w0, w1 = (-B - sq) / (2.0 * Ac), (-B + sq) / (2.0 * Ac)
    # ... whose projection on the axis, h + w u_z, lies in [0, length]
    tc, lc = tilted[cap], length[cap]
    s0, s1 = -h / uz[cap], (lc - h) / uz[cap]
    w0 = np.where(tc, np.maximum(w0, np.minimum(s0, s1)), w0)
    w1 = np.where(tc, np.minimum(w1, np.maximum(s0, s1)), w1)
    ok = (disc >= 0) & (lc > 1e-9) & (w1 >= w0) & (tc | ((h >= 0) & (h <= lc)))
    lo = np.where(ok, np.minimum(lo, az + w0), lo)
    hi = np.where(ok, np.maximum(hi, az + w1), hi)
    return lo, hi


def _box_columns(
    boxes: Sequence[Box], res: float, frame: Placement | None, margin: float
) -> tuple[np.ndarray, ...]:
    """Lattice columns crossing each box (all boxes at once), rotated by the frame's yaw about z."""
    try:
        arr = np.array([[*centre, *half] for centre, half in boxes], dtype=float)
    except (TypeError, ValueError):
        arr = np.zeros((0, 0))
    if arr.ndim != 2 or arr.shape[1] != 6 or not np.all(np.isfinite(arr)) or np.any(arr[:, 3:] + margin <= 0):
        raise InvalidInputError(f"boxes are (centre (3,), half extents (3,) > 0) pairs; got {list(boxes)!r}")
    centre = frame.to_world(arr[:, :3]) if frame is not None else arr[:, :3]
    h = arr[:, 3:] + margin
    yaw = frame.yaw if frame is not None else 0.0
    c, s = np.cos(yaw), np.sin(yaw)
    ext = np.column_stack([abs(c) * h[:, 0] + abs(s) * h[:, 1], abs(s) * h[:, 0] + abs(c) * h[:, 1]])
    k0 = np.ceil((centre[:, :2] - ext) / res).astype(np.int64)  # world-axis bounding boxes
    k1 = np.floor((centre[:, :2] + ext) / res).astype(np.int64)
    n = np.maximum(k1 - k0 + 1, 0)
    counts = n[:, 0] * n[:, 1]
    box = np.repeat(np.arange(len(arr)), counts)
    local = np.arange(box.size) - np.repeat(np.cumsum(counts) - counts, counts)
    ix = k0[box, 0] + local // n[box, 1]
    iy = k0[box, 1] + local % n[box, 1]
    dx, dy = ix * res - centre[box, 0], iy * res - centre[box, 1]
    inside = (np.abs(c * dx + s * dy) <= h[box, 0]) & (np.abs(-s * dx + c * dy) <= h[box, 1])
    zlo = np.ceil((centre[:, 2] - h[:, 2]) / res).astype(np.int64)[box]
    zhi = np.floor((centre[:, 2] + h[:, 2]) / res).astype(np.int64)[box]
    keep = inside & (zhi >= zlo)
    return ix[keep], iy[keep], zlo[keep], zhi[keep]


def _fill(ix: np.ndarray, iy: np.ndarray, lo: np.ndarray, hi: np.ndarray, shell: bool) -> np.ndarray:
    """(N, 3) integer voxel indices covered by the column intervals, without duplicates."""
    if shell:
        return _fill_dense_shell(ix, iy, lo, hi)
    # Merge overlapping intervals of the same column: sort by (column, lo) packed
    # in one integer key, then a running max of the ends splits the runs.
    z0 = lo.min()
    span = int(hi.max() - z0 + 2)
    col = (ix - ix.min()) * (iy.max() - iy.min() + 1) + (iy - iy.min())
    order = np.argsort(col * span + (lo - z0), kind="stable")
    klo = (col * span + (lo - z0))[order]
    run = np.maximum.accumulate((col * span + (hi - z0))[order])
    first = np.ones(klo.size, dtype=bool)
    first[1:] = klo[1:] > run[:-1] + 1
    starts = np.flatnonzero(first)
    ends = np.append(starts[1:] - 1, klo.size - 1)
    run_lo, run_hi = klo[starts], run[ends]
    lengths = run_hi - run_lo + 1
    offset = np.arange(int(lengths.sum())) - np.repeat(np.cumsum(lengths) - lengths, lengths)
    z = np.repeat(run_lo % span, lengths) + offset + z0
    src = order[starts]  # one original interval per run: its column's ix, iy
    return np.column_stack([np.repeat(ix[src], lengths), np.repeat(iy[src], lengths), z]).astype(float)


def _fill_dense_shell(ix: np.ndarray, iy: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    """Voxels of the covered set that have an empty face neighbour (a dense grid)."""
    x0, y0, z0 = ix.min() - 1, iy.min() - 1, lo.min() - 1
    nx, ny, nz = ix.max() - x0 + 2, iy.max() - y0 + 2, hi.max() - z0 + 2
    col = ((ix - x0) * ny + (iy - y0)) * nz
    n = int(nx * ny * nz)
    diff = np.bincount(col + (lo - z0), minlength=n) - np.bincount(col + (hi - z0 + 1), minlength=n)
    occ = np.cumsum(diff.reshape(nx, ny, nz), axis=2) > 0
    occ &= ~_interior(occ)
    i, j, k = np.nonzero(occ)
    return np.column_stack([i + x0, j + y0, k + z0]).astype(float)


def _interior(occ: np.ndarray) -> np.ndarray:
    """Voxels whose six face neighbours are all occupied."""
    inner = np.zeros_like(occ)
    core = occ[1:-1, 1:-1, 1:-1].copy()
    for axis in range(3):
        for step in (-1, 1):
            core &= np.roll(occ, step, axis=axis)[1:-1, 1:-1, 1:-1]
    inner[1:-1, 1:-1, 1:-1] = core
    return inner
