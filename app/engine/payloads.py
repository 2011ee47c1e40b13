"""Plain-JSON forms of the values an event carries for replay: trajectories and grids.

The snapshot reducer (:mod:`app.snapshot`) rebuilds what a screen showed
from events alone, so an event that starts a motion carries the whole timed
trajectory, and the instantiation carries the occupancy grid the planner
used. Both forms are exact where it matters:

- a trajectory keeps every float of its phases (JSON floats round-trip
  exactly), so sampling and halting the rebuilt trajectory gives the joint
  angles the simulated Baxter had;
- a grid is its voxels as a bitmap over their bounding box (zlib, base64),
  a few kB for a person in a wheelchair at 2 cm; the centres come back to
  within 1e-12 m.
"""

from __future__ import annotations

import base64
import zlib
from collections.abc import Mapping
from typing import Any

import numpy as np

from app.body.occupancy import OccupancyGrid
from app.errors import InvalidInputError
from app.planning.trajectory import JointTrajectory

_TRAJ_ARRAYS = (
    "waypoints",
    "seg_q0",
    "seg_delta",
    "seg_acc",
    "phase_t0",
    "phase_seg",
    "phase_s0",
    "phase_v0",
    "phase_a",
    "velocity_limits",
    "acceleration_limits",
)
GRID_ENCODING = "bitmap1"


def trajectory_payload(traj: JointTrajectory) -> dict[str, Any]:
    """Every field of a timed trajectory as lists of floats."""
    out: dict[str, Any] = {k: np.asarray(getattr(traj, k)).tolist() for k in _TRAJ_ARRAYS}
    out["duration"] = float(traj.duration)
    return out


def trajectory_from_payload(d: Mapping[str, Any]) -> JointTrajectory:
    """The trajectory of :func:`trajectory_payload`; a damaged payload raises InvalidInputError."""
    try:
        fields = {k: np.array(d[k], dtype=int if k == "phase_seg" else float) for k in _TRAJ_ARRAYS}
        for k in ("waypoints", "seg_q0", "seg_delta"):
            fields[k] = fields[k].reshape(-1, 7)
        for a in fields.values():
            a.setflags(write=False)
        return JointTrajectory(**fields, duration=float(d["duration"]))
    except (KeyError, TypeError, ValueError) as e:
        raise InvalidInputError(f"a stored trajectory is incomplete or damaged: {e}") from None


def grid_payload(grid: OccupancyGrid | None) -> dict[str, Any] | None:
    """A grid's voxels as a bitmap over their bounding box (None stays None)."""
    if grid is None:
        return None
    r = grid.resolution
    if grid.is_empty:
        return {"encoding": GRID_ENCODING, "resolution": r, "frame": grid.frame, "n": 0}
    origin = grid.points.min(axis=0)
    idx = np.round((grid.points - origin) / r).astype(np.int64)
    shape = idx.max(axis=0) + 1
    bits = np.zeros(tuple(shape), dtype=bool)
    bits[idx[:, 0], idx[:, 1], idx[:, 2]] = True
    data = zlib.compress(np.packbits(bits.reshape(-1)).tobytes(), 6)
    return {
        "encoding": GRID_ENCODING,
        "resolution": r,
        "frame": grid.frame,
        "n": int(bits.sum()),
        "origin": origin.tolist(),
        "shape": shape.tolist(),
        "bits": base64.b64encode(data).decode("ascii"),
    }


def grid_from_payload(d: Mapping[str, Any] | None) -> OccupancyGrid | None:
    """The grid of :func:`grid_payload` (voxel centres in bitmap order)."""
    if d is None:
        return None
    try:
        if d.get("encoding") != GRID_ENCODING:
            raise InvalidInputError(f"unknown grid encoding {d.get('encoding')!r} (valid: {GRID_ENCODING})")
        r = float(d["resolution"])
        if int(d["n"]) == 0:
            return OccupancyGrid(np.zeros((0, 3)), r, d.get("frame", "world"))
        shape = tuple(int(s) for s in d["shape"])
        raw = np.frombuffer(zlib.decompress(base64.b64decode(d["bits"])), np.uint8)
        flat = np.flatnonzero(np.unpackbits(raw, count=int(np.prod(shape))))  # C order, as argwhere
        idx = np.stack(np.unravel_index(flat, shape), axis=1)  # 2-4x quicker than argwhere (replay seeks)
        points = np.asarray(d["origin"], dtype=float) + idx * r
        if len(points) != int(d["n"]):
            raise InvalidInputError(f"{len(points)} voxels decoded, {d['n']} stored")
        return OccupancyGrid(points, r, d.get("frame", "world"))
    except (KeyError, TypeError, ValueError, zlib.error) as e:
        raise InvalidInputError(f"a stored occupancy grid is incomplete or damaged: {e}") from None
