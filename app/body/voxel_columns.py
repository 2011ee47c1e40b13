"""Voxelising convex shapes by lattice columns: the fast path of ``app.body.capsules``.

A capsule (or a box standing on the floor's axes up to a yaw) is convex, so
each vertical column of the voxel lattice meets it in one z interval,
computed in closed form per (x, y) column: 2D work per shape, no 3D distance
field. The intervals of all shapes are then merged per column (one sort of
packed integer keys, a running max) and expanded into voxels; overlaps give
no duplicates. Voxel centres lie at integer multiples of the resolution.
Returned indices are integer lattice coordinates (as floats); multiply by the
resolution for metres.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from app.body.person import Placement
from app.errors import InvalidInputError

Box = tuple[Sequence[float], Sequence[float]]
"""(centre (3,), half extents (3,)) [m] of an axis-aligned box in its frame."""


def capsule_columns(p0: np.ndarray, p1: np.ndarray, radius: np.ndarray, res: float) -> tuple[np.ndarray, ...]:
    """Per (x, y) lattice column crossing a capsule: (ix, iy, z index lo, z index hi).

    All capsules at once: the columns of every capsule's (x, y) bounding box
    are laid end to end, each carrying its capsule's end points and radius.
    """
    a, b, r = p0, p1, radius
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
    zlo, zhi = _capsule_z_interval(ix * res, iy * res, cap, p0, p1, radius)
    klo, khi = np.ceil(zlo / res), np.floor(zhi / res)
    keep = khi >= klo
    return ix[keep], iy[keep], klo[keep].astype(np.int64), khi[keep].astype(np.int64)


def _capsule_z_interval(
    x: np.ndarray, y: np.ndarray, cap: np.ndarray, a: np.ndarray, b: np.ndarray, radius: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """z range [m] where the vertical line (x, y) is inside capsule ``cap`` (lo > hi if it misses).

    Per element: (N,) x, y and capsule index. The capsule is the union of
    two end spheres and a cylinder part; being convex, its cut with a line is
    one interval: the hull of the three cuts. Per-capsule constants are
    computed once per capsule, then spread to the columns.
    """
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


def box_columns(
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


def fill_columns(
    ix: np.ndarray, iy: np.ndarray, lo: np.ndarray, hi: np.ndarray, shell: bool, res: float = 1.0
) -> np.ndarray:
    """(N, 3) voxel centres [lattice index x ``res``] covered by the column intervals, no duplicates."""
    if shell:
        return _fill_dense_shell(ix, iy, lo, hi) * res
    # Merge overlapping intervals of the same column: sort by (column, lo) packed
    # in one integer key, then a running max of the ends splits the runs.
    z0 = lo.min()
    span = int(hi.max() - z0 + 2)
    col = (ix - ix.min()) * (iy.max() - iy.min() + 1) + (iy - iy.min())
    key = col * span + (lo - z0)
    order = np.argsort(key, kind="stable")
    klo = key[order]
    run = np.maximum.accumulate((col * span + (hi - z0))[order])
    first = np.ones(klo.size, dtype=bool)
    first[1:] = klo[1:] > run[:-1] + 1
    starts = np.flatnonzero(first)
    ends = np.append(starts[1:] - 1, klo.size - 1)
    run_lo = klo[starts]
    lengths = run[ends] - run_lo + 1
    src = order[starts]  # one original interval per run: its column's ix, iy
    out = np.empty((int(lengths.sum()), 3))
    out[:, 0] = np.repeat(ix[src] * res, lengths)
    out[:, 1] = np.repeat(iy[src] * res, lengths)
    # z index = the run's first + 0, 1, 2, ... within the run
    step = np.ones(out.shape[0])
    first_of_run = np.cumsum(lengths) - lengths
    step[first_of_run] = (run_lo % span + z0) - np.append(0, (run_lo % span + z0 + lengths - 1)[:-1])
    out[:, 2] = np.cumsum(step) * res
    return out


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
