"""The occupancy grid: the person (and wheelchair) as voxel centres in world.

Built by ``app.body.capsules`` from a skeleton or by ``app.vision.depth`` from
a depth image; consumed by the collision model (a coal octree) and the UI.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from app.errors import InvalidInputError

DEFAULT_RESOLUTION = 0.02  # [m]


@dataclass(frozen=True)
class OccupancyGrid:
    """Occupied voxels: centres (N, 3) [m] in ``frame`` at ``resolution`` [m]."""

    points: np.ndarray
    """(N, 3) float64 voxel centres, C-contiguous, read-only."""
    resolution: float = DEFAULT_RESOLUTION
    """Edge length of a voxel [m]."""
    frame: str = "world"
    """Frame of ``points``: ``"world"``, or ``"person"`` for a grid moved by a placement."""

    def __post_init__(self) -> None:
        p = np.ascontiguousarray(self.points, dtype=np.float64)
        if p.ndim != 2 or p.shape[1] != 3:
            raise InvalidInputError(f"occupancy grid points must have shape (N, 3); got {p.shape}")
        if not np.all(np.isfinite(p)):
            raise InvalidInputError("occupancy grid points must be finite (found NaN or inf)")
        if not (np.isfinite(self.resolution) and 0.001 <= self.resolution <= 0.5):
            raise InvalidInputError(
                f"occupancy grid resolution must be in [0.001, 0.5] m; got {self.resolution!r}"
            )
        p.setflags(write=False)
        object.__setattr__(self, "points", p)
        object.__setattr__(self, "resolution", float(self.resolution))

    def __len__(self) -> int:
        return int(self.points.shape[0])

    @property
    def is_empty(self) -> bool:
        return len(self) == 0
