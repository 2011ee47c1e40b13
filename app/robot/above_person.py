"""A quick proof that the moving arm is clear of the person's grid: every part of it above the body.

Most configurations the planner checks (the dense samples of a reach from the
tucked home pose to a goal over the head) keep the arm well away from the
person, yet the exact octree test costs ~40% of a check. This test proves, for
a whole batch of configurations in numpy, that the arm cannot touch the grid,
so that the exact check may leave the person's pairs out; it never proves a
collision (that stays with coal).

The proof:

- each moving collision object is covered by spheres (:class:`ArmSpheres`): a
  cylinder of radius r cut into k slabs of half-length at most r/2, one sphere
  of radius sqrt(r^2 + (h/k)^2) about each slab; a box cut along its longest
  side likewise; a sphere is itself; anything else by its local bounding box;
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
from collections.abc import Sequence

import coal
import numpy as np
import pinocchio as pin
from scipy.ndimage import maximum_filter

from app.robot.batch_fk import ChainFK


def covering_spheres(geometry: object, placement: pin.SE3) -> tuple[np.ndarray, np.ndarray]:
    """Centres (K, 3) in the parent joint's frame and radii (K,) of spheres covering ``geometry``."""
    if isinstance(geometry, coal.Sphere):
        return placement.translation[None].copy(), np.array([geometry.radius])
    if isinstance(geometry, coal.Cylinder):
        r, h = float(geometry.radius), float(geometry.halfLength)
        centre, half, axis, radial = np.zeros(3), np.array([r, r, h]), 2, r
        k = max(1, math.ceil(2.0 * h / r))  # slabs of half-length <= r / 2
    else:
        if isinstance(geometry, coal.Box):
            centre, half = np.zeros(3), np.asarray(geometry.halfSide, dtype=float)
        else:
            geometry.computeLocalAABB()
            box = geometry.aabb_local
            centre, half = 0.5 * (box.min_ + box.max_), 0.5 * (box.max_ - box.min_)
        small, middle, axis = np.argsort(half)
        radial = float(np.hypot(half[small], half[middle]))
        k = max(1, math.ceil(half[axis] / max(half[middle], 1e-6)))  # slabs about as long as wide
    h_slab = half[axis] / k
    offsets = (-half[axis] + h_slab * (2 * np.arange(k) + 1))[:, None] * np.eye(3)[axis]
    local = centre + offsets
    centres = (placement.rotation @ local.T).T + placement.translation
    return centres, np.full(k, math.hypot(radial, h_slab))


class ArmSpheres:
    """Spheres covering chosen collision objects of an arm, placed for a batch of configurations."""

    def __init__(self, model: pin.Model, objects: Sequence[pin.GeometryObject]):
        self.fk = ChainFK(model)
        groups: dict[int, list[tuple[np.ndarray, np.ndarray]]] = {}
        for go in objects:
            if go.parentJoint == 0:
                continue  # fixed objects are not the arm
            groups.setdefault(int(go.parentJoint), []).append(covering_spheres(go.geometry, go.placement))
        self._joints = sorted(groups)
        self._local = [np.vstack([c for c, _ in groups[j]]) for j in self._joints]
        radii = [np.concatenate([r for _, r in groups[j]]) for j in self._joints]
        self.radii = np.concatenate(radii) if radii else np.zeros(0)
        """(K,) [m] sphere radii, in the order of :meth:`centres`' spheres."""

    def centres(self, Q: np.ndarray, frame: tuple[np.ndarray, np.ndarray] | None = None) -> np.ndarray:
        """(N, 3, K) sphere centres (coordinates on the middle axis) at the rows of Q (N, 7).

        In the model's base frame, or in frame F given ``frame`` = (R_F_base, p_F_base).
        """
        if not self._joints:
            return np.zeros((len(Q), 3, 0))
        placements = self.fk.placements(Q, upto=self._joints[-1], base=frame)
        parts = zip(self._joints, self._local, strict=True)
        return np.concatenate([ChainFK.points(placements[j - 1], local) for j, local in parts], axis=2)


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
        self._flat = self.top.ravel()
        self._origin = lo * self.res  # [m] corner of the map's entry [0, 0]

    def clear(self, centres: np.ndarray, radii: np.ndarray) -> np.ndarray:
        """(N,) True where every sphere (centres (N, 3, K) in the octree frame, radii (K,)) is above."""
        if np.any(radii > self.max_radius):
            raise ValueError("a sphere is larger than the height map's window allows")
        nx, ny = self.top.shape
        inv = 1.0 / self.res
        i = np.clip(np.floor((centres[:, 0] - self._origin[0]) * inv), 0, nx - 1).astype(np.intp)
        j = np.clip(np.floor((centres[:, 1] - self._origin[1]) * inv), 0, ny - 1).astype(np.intp)
        return (centres[:, 2] - radii > self._flat[i * ny + j]).all(axis=1)
