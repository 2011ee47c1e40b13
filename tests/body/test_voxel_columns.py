"""Column intervals -> voxels: overlaps merged, no duplicates, shells."""

from __future__ import annotations

import numpy as np
import pytest

from app.body.person import Placement
from app.body.voxel_columns import box_columns, capsule_columns, fill_columns
from app.errors import InvalidInputError


def _arr(*v):
    return np.array(v, dtype=np.int64)


def test_overlapping_and_touching_intervals_of_a_column_become_one_run():
    # column (0, 0): [0, 3] and [2, 6] overlap, [7, 8] touches, [10, 10] is apart; column (1, 0): [5, 5]
    pts = fill_columns(
        _arr(0, 0, 0, 0, 1), _arr(0, 0, 0, 0, 0), _arr(0, 2, 7, 10, 5), _arr(3, 6, 8, 10, 5), False
    )
    keys = sorted(map(tuple, pts.astype(int).tolist()))
    assert keys == [(0, 0, z) for z in [*range(9), 10]] + [(1, 0, 5)]
    assert len(keys) == len(set(keys))


def test_resolution_scales_the_centres():
    pts = fill_columns(_arr(2), _arr(-3), _arr(4), _arr(5), False, res=0.02)
    assert np.allclose(pts, [[0.04, -0.06, 0.08], [0.04, -0.06, 0.10]])


def test_shell_of_a_solid_block_is_its_surface():
    ix, iy = np.meshgrid(np.arange(5), np.arange(5), indexing="ij")
    n = ix.size
    pts = fill_columns(ix.ravel(), iy.ravel(), np.zeros(n, np.int64), np.full(n, 4, np.int64), True)
    assert len(pts) == 5**3 - 3**3


def test_a_vertical_capsule_fills_its_cylinder_and_caps():
    ix, iy, lo, hi = capsule_columns(
        np.array([[0.0, 0.0, 0.0]]), np.array([[0.0, 0.0, 1.0]]), np.array([0.1]), 0.1
    )
    centre = (ix == 0) & (iy == 0)
    assert lo[centre].tolist() == [-1] and hi[centre].tolist() == [11]
    assert set(zip(ix.tolist(), iy.tolist(), strict=True)) == {(0, 0), (1, 0), (-1, 0), (0, 1), (0, -1)}


def test_boxes_turn_with_their_frame_and_bad_boxes_are_refused():
    box = [((0.0, 0.0, 0.5), (0.32, 0.05, 0.1))]
    ix, iy, _, _ = box_columns(box, 0.1, Placement(0.0, 0.0, np.pi / 2), 0.0)
    assert set(ix.tolist()) == {0} and set(iy.tolist()) == {-3, -2, -1, 0, 1, 2, 3}  # long side along y now
    with pytest.raises(InvalidInputError):
        box_columns([((0, 0, 0), (0.1, 0.1))], 0.1, None, 0.0)
    with pytest.raises(InvalidInputError):
        box_columns([((0, 0, float("nan")), (0.1, 0.1, 0.1))], 0.1, None, 0.0)
