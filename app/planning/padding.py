"""Padding of the occupancy grid for planning: what makes discrete checks safe between samples.

The dense check tests configurations at most 0.01 rad and 1 cm of gripper
motion apart (``app.planning.recheck``); between two samples the arm can
still graze an obstacle by up to about that much (the benchmark found
fingers 0.6 mm inside the grid between samples 1 cm apart). The planner
therefore checks against the request's grid grown by whole voxels: every
voxel's 26 neighbours are added, which covers everything within one voxel
edge (2 cm at the default resolution) of the original voxels, more than the
1 cm the arm can move between samples. The grid of the request (and of the
UI) stays as it is; only the planner's collision model is padded.

Points are snapped to a lattice through the first point (exact for grids
built on the ``k * resolution`` lattice); a snapped voxel moves by at most
half an edge, which the one-voxel growth still covers.
"""

from __future__ import annotations

import numpy as np

from app.body.occupancy import OccupancyGrid


def pad_grid(grid: OccupancyGrid, voxels: int = 1, shell: bool = True) -> OccupancyGrid:
    """``grid`` grown by ``voxels`` voxels in every direction (26-neighbourhood), same frame.

    ``shell``: return only the grown solid's surface voxels (those with an empty face neighbour):
    the collision model keeps only surface voxels anyway (``app.robot.collision``), and a third
    as many points are quicker to hand over and to build an octree from.
    """
    if voxels <= 0 or grid.is_empty:
        return grid
    res = grid.resolution
    origin = grid.points[0]
    cols = np.ascontiguousarray(grid.points.T)  # (3, N): reductions per axis run contiguous
    keys = np.rint((cols - origin[:, None]) * (1.0 / res)).astype(np.int32)
    pad = voxels + 1  # one spare layer so that the surface test needs no bounds checks
    lo = keys.min(axis=1) - pad
    occupied = np.zeros(tuple(keys.max(axis=1) - lo + pad + 1), dtype=bool)
    occupied[tuple(keys - lo[:, None])] = True
    for axis in range(3):  # a cube dilation is three 1-D dilations (separable)
        occupied = _grow_along(occupied, axis, voxels)
    if shell:
        occupied[1:-1, 1:-1, 1:-1] &= ~_interior(occupied)
    idx = np.nonzero(occupied)
    points = np.column_stack([(i + lo[a]) * res + origin[a] for a, i in enumerate(idx)])
    return OccupancyGrid(points, res, grid.frame)


def _grow_along(a: np.ndarray, axis: int, n: int) -> np.ndarray:
    out = a.copy()
    m = np.moveaxis(a, axis, 0)
    o = np.moveaxis(out, axis, 0)  # a view: writes go to out
    for k in range(1, n + 1):
        o[k:] |= m[:-k]
        o[:-k] |= m[k:]
    return out


def _interior(o: np.ndarray) -> np.ndarray:
    """Cells (of o[1:-1, 1:-1, 1:-1]) that are occupied with all six face neighbours occupied."""
    c = o[1:-1, 1:-1, 1:-1]
    return np.asarray(
        c & o[:-2, 1:-1, 1:-1] & o[2:, 1:-1, 1:-1] & o[1:-1, :-2, 1:-1] & o[1:-1, 2:, 1:-1]
        & o[1:-1, 1:-1, :-2] & o[1:-1, 1:-1, 2:]
    )  # fmt: skip
