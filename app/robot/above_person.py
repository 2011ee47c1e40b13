"""A quick proof that the moving arm is clear of the person's grid: every part of it above the body.

Most configurations the planner checks (the dense samples of a reach from the
tucked home pose to a goal over the head) keep the arm well away from the
person, yet the exact octree test is a large part of a check's cost. This
test proves, for a whole batch of configurations (compiled, in
:mod:`app.robot.batch_proofs`), that the arm cannot touch the grid, so that
the exact check may leave the person's pairs out; it never proves a
collision (that stays with coal).

The proof:

- each moving collision object that may touch the person is covered by
  spheres (:mod:`app.robot.arm_spheres`);
- the grid is summarised by a height map (:class:`Heightmap`): for each
  column of octree cells (the octree's own lattice, cell k = floor(x / res)),
  the top of its highest occupied cell, then the maximum over a square window
  of w = ceil(rho_max / res) columns either way;
- a sphere of radius rho <= rho_max centred in column c can only meet cells of
  the columns within w of c (a cell w + 1 columns away is more than w * res >=
  rho away across); if its lowest point is above the window's top, it meets
  no cell, and if every sphere of every object that may touch the person is
  so, the arm is clear of the grid.

"Above" is along the grid's own z axis, whatever its placement; spheres
outside the map's columns see no cell at all.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit
from scipy.ndimage import maximum_filter


class Heightmap:
    """Window maxima of the tops of a voxel grid's columns, on the octree's lattice (octree frame)."""

    def __init__(self, points: np.ndarray, resolution: float, max_radius: float):
        self.res = float(resolution)
        self.max_radius = float(max_radius)
        self.window = max(1, math.ceil(max_radius / self.res - 1e-9))
        cells = np.floor(np.asarray(points, dtype=float) / self.res).astype(np.int64)
        margin = self.window + 1  # the map's border columns see no cell: lookups clip onto them
        lo = cells[:, :2].min(axis=0) - margin  # column of the map's entry [0, 0]
        shape = tuple(int(v) for v in cells[:, :2].max(axis=0) - lo + margin + 1)
        top = np.full(shape, -np.inf)
        np.maximum.at(top, (cells[:, 0] - lo[0], cells[:, 1] - lo[1]), (cells[:, 2] + 1) * self.res)
        self.top = maximum_filter(top, size=2 * self.window + 1, mode="constant", cval=-np.inf)
        """Per column: the highest cell top [m] within ``window`` columns either way (-inf: none)."""
        self.origin = (lo * self.res).astype(float)
        """[m] (x, y) corner of the map's entry [0, 0] in the octree frame."""


@njit(cache=True)
def column_top(top, origin, inv_res, x, y):  # type: ignore[no-untyped-def]  # numba types it; pragma: no cover
    """The height map's value [m] for a point (x, y) of the octree frame (-inf beyond the map)."""
    i = min(max(math.floor((x - origin[0]) * inv_res), 0), top.shape[0] - 1)
    j = min(max(math.floor((y - origin[1]) * inv_res), 0), top.shape[1] - 1)
    return top[i, j]
