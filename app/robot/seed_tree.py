"""Exact nearest neighbours among the IK seed table's features, compiled and compact.

The IK asks for the few seed configurations whose gripper pose is nearest its
goal (:mod:`app.robot.seeds`), usually right after a new occupancy grid has
flushed the processor's caches. What such a query costs is the memory it
reads, so the tree is small: a balanced KD-tree over the table (split at the
median of the widest dimension, leaves of at most ``LEAF`` entries), nodes as
two flat arrays (split dimension, split value), the features in float32 in
leaf order, so that each leaf is read from one place. The search is the usual
exact one (nearest child first, the other only while it may hold something
nearer than the k-th best, with the per-dimension offsets of Arya and Mount
for the bound), in numba. Distances are computed in float64 from the float32
features; ``tests/robot/test_seeds.py`` compares the answers with scipy's
cKDTree.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from app.errors import InvalidInputError, ModelError

LEAF = 8  # features per leaf at most


class SeedTree:
    """A balanced KD-tree over (N, D) features; :meth:`query` gives the k nearest, exactly."""

    def __init__(self, features: np.ndarray):
        f = np.asarray(features, dtype=float)
        if f.ndim != 2 or len(f) == 0:
            raise InvalidInputError(f"features need shape (N, D) with N > 0, not {f.shape}")
        n = len(f)
        self.depth = max(0, math.ceil(math.log2(n / LEAF))) if n > LEAF else 0
        n_inner = (1 << self.depth) - 1
        self._dim = np.zeros(max(n_inner, 1), dtype=np.int64)
        self._value = np.zeros(max(n_inner, 1))
        n_leaves = 1 << self.depth
        self._start = np.zeros(n_leaves + 1, dtype=np.int64)
        order = np.arange(n)
        self._split(f, order, 0, 0, n, 0)
        self._start[n_leaves] = n
        self.order = order
        """Row of ``features`` of each tree entry (the tree stores the features in this order)."""
        self._data = np.ascontiguousarray(f[order], dtype=np.float32)
        self.query(f[0], 1)  # loads the compiled search now, not inside a timed IK solve

    @staticmethod
    def from_arrays(features: np.ndarray, arrays: dict[str, np.ndarray]) -> SeedTree:
        """The tree of :meth:`arrays` over ``features`` already in its order (no build)."""
        tree = SeedTree.__new__(SeedTree)
        tree._dim, tree._value, tree._start = arrays["tree_dim"], arrays["tree_value"], arrays["tree_start"]
        tree.depth = int(round(math.log2(len(tree._start) - 1)))
        if len(tree._start) - 1 != 1 << tree.depth or tree._start[-1] != len(features):
            raise ModelError("the stored tree does not fit the features")
        tree.order = np.arange(len(features))
        tree._data = np.ascontiguousarray(features, dtype=np.float32)
        tree.query(features[0], 1)  # loads the compiled search now, not inside a timed IK solve
        return tree

    def arrays(self) -> dict[str, np.ndarray]:
        """The tree's own arrays, to store beside the features in the tree's order."""
        return {"tree_dim": self._dim, "tree_value": self._value, "tree_start": self._start}

    def kernel_arrays(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, int]:
        """(data, dims, values, start, depth): the search's arguments, for a compiled caller."""
        return self._data, self._dim, self._value, self._start, self.depth

    def _split(self, f: np.ndarray, order: np.ndarray, node: int, lo: int, hi: int, level: int) -> None:
        if level == self.depth:
            self._start[node - ((1 << self.depth) - 1)] = lo
            return
        part = f[order[lo:hi]]
        dim = int(np.argmax(part.max(axis=0) - part.min(axis=0))) if hi > lo else 0
        mid = (lo + hi) // 2
        if hi - lo > 1:
            k = np.argpartition(part[:, dim], mid - lo)
            order[lo:hi] = order[lo:hi][k]
        self._dim[node] = dim
        self._value[node] = float(f[order[mid], dim]) if hi > lo else 0.0
        self._split(f, order, 2 * node + 1, lo, mid, level + 1)
        self._split(f, order, 2 * node + 2, mid, hi, level + 1)

    def query(self, x: np.ndarray, k: int) -> tuple[np.ndarray, np.ndarray]:
        """(distances (k,), rows of the features (k,)) of the k nearest to x, nearest first."""
        k = min(int(k), len(self.order))
        dist = np.full(k, np.inf)
        idx = np.full(k, -1, dtype=np.int64)
        x = np.array(x, dtype=float)  # a writable float copy: one compiled signature
        _query(*self.kernel_arrays(), x, dist, idx)
        return np.sqrt(dist), self.order[idx]


@njit(cache=True)
def _query(data, dims, values, start, depth, x, best_d, best_i):  # type: ignore[no-untyped-def]  # numba types it; pragma: no cover
    """k nearest (squared distances, tree entries) into best_d, best_i, kept sorted."""
    k = best_d.shape[0]
    n_dim = x.shape[0]
    first_leaf = (1 << depth) - 1
    # Stack of (node, bound, offsets): the bound is the squared distance from x to the node's cell
    # as far as the splits above it tell (sum of the squared per-dimension offsets).
    stack_node = np.empty(2 * depth + 2, dtype=np.int64)
    stack_bound = np.empty(2 * depth + 2)
    stack_off = np.zeros((2 * depth + 2, n_dim))
    top = 0
    stack_node[0], stack_bound[0] = 0, 0.0
    while top >= 0:
        node, bound = stack_node[top], stack_bound[top]
        off = stack_off[top].copy()
        top -= 1
        if bound >= best_d[k - 1]:
            continue
        while node < first_leaf:
            d, v = dims[node], values[node]
            diff = x[d] - v
            near, far = (2 * node + 1, 2 * node + 2) if diff < 0.0 else (2 * node + 2, 2 * node + 1)
            far_bound = bound - off[d] * off[d] + diff * diff
            if far_bound < best_d[k - 1]:
                top += 1
                stack_node[top], stack_bound[top] = far, far_bound
                stack_off[top, :] = off
                stack_off[top, d] = abs(diff)
            node = near
        leaf = node - first_leaf
        for i in range(start[leaf], start[leaf + 1]):
            s = 0.0
            for j in range(n_dim):
                t = x[j] - data[i, j]
                s += t * t
            if s < best_d[k - 1]:
                m = k - 1
                while m > 0 and best_d[m - 1] > s:
                    best_d[m], best_i[m] = best_d[m - 1], best_i[m - 1]
                    m -= 1
                best_d[m], best_i[m] = s, i
