"""Grid padding: the planner's grid covers everything within one voxel of the request's grid."""

from __future__ import annotations

import numpy as np

from app.body.occupancy import OccupancyGrid
from app.planning.padding import pad_grid


def _covered(grid: OccupancyGrid, pts: np.ndarray) -> np.ndarray:
    """Which points lie inside some voxel cube of the grid."""
    d = np.abs(pts[:, None, :] - grid.points[None, :, :])
    return np.any(np.all(d <= grid.resolution / 2 + 1e-12, axis=2), axis=1)


def test_padding_keeps_every_voxel_and_covers_one_voxel_around(ball):
    g = ball(np.array([1.0, 0.0, 1.2]), 0.07)
    p = pad_grid(g, shell=False)
    keys = {tuple(np.rint(x / 0.02).astype(int)) for x in p.points}
    assert all(tuple(np.rint(x / 0.02).astype(int)) in keys for x in g.points)
    assert len(p) > len(g) and p.frame == g.frame and p.resolution == g.resolution
    rng = np.random.default_rng(0)
    # points within one voxel edge (in every axis) of an original voxel's cube: all covered
    near = g.points[rng.integers(len(g), size=300)] + rng.uniform(-0.03, 0.03, (300, 3))
    assert _covered(p, near).all()
    far = g.points.mean(axis=0) + np.array([[0.2, 0.0, 0.0], [0.0, 0.0, -0.2]])
    assert not _covered(p, far).any()


def test_two_voxels_pad_further():
    g = OccupancyGrid(np.array([[0.0, 0.0, 0.0]]))
    assert len(pad_grid(g, 1, shell=False)) == 27 and len(pad_grid(g, 2, shell=False)) == 125
    assert len(pad_grid(g, 1)) == 26 and len(pad_grid(g, 2)) == 125 - 27  # the surface only


def test_shell_is_the_surface_of_the_padded_solid(ball):
    g = ball(np.array([0.5, 0.3, 1.0]), 0.09)
    solid, shell = pad_grid(g, shell=False), pad_grid(g)
    key = {tuple(np.rint(x / 0.02).astype(int)) for x in solid.points}
    faces = [(1, 0, 0), (-1, 0, 0), (0, 1, 0), (0, -1, 0), (0, 0, 1), (0, 0, -1)]
    surface = {k for k in key if any((k[0] + a, k[1] + b, k[2] + c) not in key for a, b, c in faces)}
    assert {tuple(np.rint(x / 0.02).astype(int)) for x in shell.points} == surface
    assert len(shell) < len(solid)


def test_points_off_the_lattice_are_still_covered():
    pts = np.array([[0.013, 0.007, 0.501], [0.051, 0.007, 0.501]])
    g = OccupancyGrid(pts, 0.02)
    p = pad_grid(g, shell=False)
    cube_corners = pts[:, None, :] + 0.01 * np.array(
        [[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)]
    )
    assert _covered(p, cube_corners.reshape(-1, 3)).all()


def test_nothing_to_pad():
    empty = OccupancyGrid(np.zeros((0, 3)))
    assert pad_grid(empty) is empty
    g = OccupancyGrid(np.ones((1, 3)), frame="person")
    assert pad_grid(g, 0) is g and pad_grid(g).frame == "person"
