"""The person's occupancy grid as a coal octree: surface voxels, on the octree's own lattice."""

from __future__ import annotations

import coal
import numpy as np


def lattice_offset(points: np.ndarray, resolution: float) -> np.ndarray:
    """Shift that puts lattice-aligned voxel centres on the octree's own voxel centres.

    coal/octomap voxels are centred at (k + 1/2) * resolution, grid builders use
    k * resolution: without this shift every voxel would be quantised half a
    voxel off.
    """
    shift: np.ndarray = np.mod(points[0], resolution) - 0.5 * resolution
    return shift


def surface_voxels(points: np.ndarray, resolution: float) -> np.ndarray:
    """The voxels of a grid on a lattice that have an empty face neighbour (all points if not on one).

    Why the interior can go: the arm's collision objects form one connected
    body (each overlaps another in every configuration sampled; convex
    primitives), rooted at the shoulder, outside the person. If any object
    meets the grid's solid, that body joins a point inside the solid to one
    outside, so it crosses the solid's boundary, and any crossing point lies in
    a voxel with an empty face neighbour (of the cubes around a face, edge or
    corner of the boundary, some occupied one is face-adjacent to an empty
    one). So the surface gives the same answers as the solid
    (tests/robot/test_collision.py compares both), and an octree of ~1/4 of the
    voxels builds and frees ~2-4x faster.
    """
    if len(points) == 0:
        return points
    rel = np.ascontiguousarray((points - points[0]).T)  # (3, N) rows: reductions along them are fast
    k = np.rint(rel * (1.0 / resolution)).astype(np.int64)
    if np.abs(k * resolution - rel).max() > 1e-6 * resolution:
        return points
    k -= k.min(axis=1, keepdims=True) - 1
    dims = k.max(axis=1) + 2
    flat = (k[0] * dims[1] + k[1]) * dims[2] + k[2]
    occ = np.zeros(int(np.prod(dims)), dtype=bool)
    occ[flat] = True
    occ = occ.reshape(dims)
    inner = np.zeros(dims, dtype=bool)
    inner[1:-1, 1:-1, 1:-1] = (
        occ[1:-1, 1:-1, 1:-1]
        & occ[:-2, 1:-1, 1:-1]
        & occ[2:, 1:-1, 1:-1]
        & occ[1:-1, :-2, 1:-1]
        & occ[1:-1, 2:, 1:-1]
        & occ[1:-1, 1:-1, :-2]
        & occ[1:-1, 1:-1, 2:]
    )
    surface: np.ndarray = points[~inner.ravel()[flat]]
    return surface


def make_octree(points: np.ndarray, resolution: float) -> coal.OcTree:
    tree = coal.makeOctree(np.ascontiguousarray(points, dtype=np.float64), resolution)
    tree.computeLocalAABB()  # makeOctree leaves it unset; the broadphase needs it
    return tree
