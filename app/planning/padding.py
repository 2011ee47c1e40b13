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


def pad_grid(grid: OccupancyGrid, voxels: int = 1) -> OccupancyGrid:
    """``grid`` grown by ``voxels`` voxels in every direction (26-neighbourhood), same frame."""
    if voxels <= 0 or grid.is_empty:
        return grid
    res = grid.resolution
    origin = grid.points[0]
    keys = np.rint((grid.points - origin) / res).astype(np.int64)
    lo = keys.min(axis=0) - voxels
    shape = keys.max(axis=0) - lo + voxels + 1
    occupied = np.zeros(tuple(shape), dtype=bool)
    occupied[tuple((keys - lo).T)] = True
    for axis in range(3):  # a cube dilation is three 1-D dilations (separable)
        occupied = _grow_along(occupied, axis, voxels)
    points = (np.argwhere(occupied) + lo) * res + origin
    return OccupancyGrid(points, res, grid.frame)


def _grow_along(a: np.ndarray, axis: int, n: int) -> np.ndarray:
    out = a.copy()
    m = np.moveaxis(a, axis, 0)
    o = np.moveaxis(out, axis, 0)  # a view: writes go to out
    for k in range(1, n + 1):
        o[k:] |= m[:-k]
        o[:-k] |= m[k:]
    return out
