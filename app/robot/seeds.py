"""A table of IK seeds: forward kinematics of many self-collision-free configurations.

IK starts from the stored configurations whose gripper pose is nearest the
goal (a KD-tree on position and two axes of the orientation,
:mod:`app.robot.seed_tree`), so that a few Newton steps suffice. The table
is built once per arm and robot model and cached on disk under
``$DRESSING_CACHE_DIR`` (default ``<project>/.cache``), keyed by a hash of
the URDF, the SRDF and the home configuration of the other arm (the
self-collision filter depends on it).
"""

from __future__ import annotations

import hashlib
from collections.abc import Iterator
from dataclasses import dataclass
from typing import Any

import numpy as np
import pinocchio as pin

from app.paths import atomic_write, cache_dir
from app.robot.model import ArmModel, BaxterModel
from app.robot.seed_tree import SeedTree

SEED_TABLE_VERSION = 4  # bump when the table's content, order, features or tree change
ORIENTATION_WEIGHT = 0.25  # [m] feature distance of a unit change of a gripper axis


def pose_features(p: np.ndarray, R: np.ndarray) -> np.ndarray:
    """(9,) features of a gripper pose in base: position [m], weighted x and z axes."""
    return np.concatenate([p, ORIENTATION_WEIGHT * R[:, 0], ORIENTATION_WEIGHT * R[:, 2]])


@dataclass
class SeedTable:
    """Configurations ``q`` (N, 7) [rad] and their gripper features (N, 9) in the base frame.

    Kept in the order of its KD-tree's leaves (rows are reordered when the tree is built here);
    ``tree`` given: the table is already in that tree's order (as stored on disk).
    """

    q: np.ndarray
    features: np.ndarray
    tree: SeedTree | None = None

    def __post_init__(self) -> None:
        if self.tree is None:
            tree = SeedTree(self.features)
            self.q, self.features = self.q[tree.order], self.features[tree.order]
            self.tree = SeedTree.from_arrays(self.features, tree.arrays())

    def nearest(self, features: np.ndarray, k: int, first: int | None = None) -> Iterator[np.ndarray]:
        """Up to k configurations (7,), nearest gripper pose to ``features`` first.

        Lazily: the ``first`` nearest are fetched at once, the rest only if the
        caller asks for more (a query costs ~30 us, ~75 us after the caches were flushed).
        """
        for _, q in self.nearest_scored(features, k, first):
            yield q

    def nearest_scored(
        self, features: np.ndarray, k: int, first: int | None = None
    ) -> Iterator[tuple[float, np.ndarray]]:
        """As :meth:`nearest`, with each configuration's feature distance to ``features``."""
        first = k if first is None else min(first, k)
        tree = self.tree
        assert tree is not None  # built in __post_init__
        dist, idx = tree.query(features, first)
        yield from zip(dist.tolist(), self.q[idx], strict=True)
        if k > first:
            dist, idx = tree.query(features, k)
            yield from zip(dist[first:].tolist(), self.q[idx[first:]], strict=True)


def _key(baxter: BaxterModel, arm: ArmModel, n: int, seed: int) -> str:
    h = hashlib.sha256()
    h.update(baxter.assets.urdf.read_bytes())
    h.update(baxter.assets.srdf.read_bytes())
    other = "left" if arm.arm == "right" else "right"
    h.update(np.asarray(baxter.config.home[other], dtype=float).tobytes())
    h.update(f"{arm.arm}:{n}:{seed}:{SEED_TABLE_VERSION}:{ORIENTATION_WEIGHT}".encode())
    return h.hexdigest()[:16]


def build_seed_table(baxter: BaxterModel, arm: ArmModel, n: int, seed: int = 12345) -> SeedTable:
    """Sample n self-collision-free configurations uniformly within the limits (slow: seconds)."""
    from app.robot.collision import CollisionChecker  # local: collision imports model only

    checker = CollisionChecker(baxter, arm.arm)
    rng = np.random.default_rng(seed)
    qs: list[np.ndarray] = []
    feats: list[np.ndarray] = []
    model, data, fid = arm.model, arm.model.createData(), arm.gripper_frame_id
    while len(qs) < n:
        q = rng.uniform(arm.lower, arm.upper)
        if not checker.is_valid(q):
            continue
        pin.framesForwardKinematics(model, data, q)
        M = data.oMf[fid]
        qs.append(q)
        feats.append(pose_features(M.translation, M.rotation))
    return SeedTable(np.array(qs), np.array(feats))


_LOADED: dict[tuple[str, int, int], SeedTable] = {}
"""Tables read from disk in this process, by (file, its mtime [ns], its size): read once."""


def load_seed_table(baxter: BaxterModel, arm: ArmModel, n: int = 20000) -> SeedTable:
    """The cached table, built and saved on first use.

    A table read from disk is kept in memory, as long as its file is unchanged: each new
    feasible set's IK solvers read both arms' tables (0.15 s a build), the planner's its own.
    Nobody changes a table once loaded.
    """
    prefix = f"ik_seeds_{arm.arm}_{n}_"
    path = cache_dir() / f"{prefix}{_key(baxter, arm, n, 12345)}.npz"
    if path.is_file():
        try:
            st = path.stat()
            key = (str(path), st.st_mtime_ns, st.st_size)
            if key in _LOADED:
                return _LOADED[key]
            with np.load(path) as z:
                features = z["features"]
                table = SeedTable(z["q"], features, SeedTree.from_arrays(features, dict(z)))
            for old in [k for k in _LOADED if k[0] == key[0]]:  # the same file, since changed
                del _LOADED[old]
            _LOADED[key] = table
            return table
        except (OSError, ValueError, KeyError):
            pass  # corrupt cache: rebuild
    table = build_seed_table(baxter, arm, n)
    try:
        assert table.tree is not None
        with atomic_write(path) as tmp:
            arrays: dict[str, Any] = {"q": table.q, "features": table.features, **table.tree.arrays()}
            np.savez(tmp, **arrays)
        for stale in path.parent.glob(f"{prefix}*.npz"):  # tables of an older model or home
            if stale != path:
                stale.unlink(missing_ok=True)
    except OSError:
        pass  # read-only location: keep the table in memory only
    return table
