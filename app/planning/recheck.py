"""Dense checking of joint-space segments: the guarantee that no returned path collides.

A segment qa -> qb is sampled so that consecutive samples differ by at most
``max_step_rad`` in every joint (max-norm) AND the gripper moves at most
``max_gripper_step_m`` between them (distance between the gripper positions
at consecutive samples, from forward kinematics; refined until it holds).
Samples are visited coarse to fine (every 2^k-th first), so a colliding
segment is usually rejected after a few checks, while a free one costs all.

:class:`SegmentChecker` remembers, for one request (one environment), which
segments it has already checked at this density: the shortcutter and the
direct-path test check their segments with it, and the final re-check then
checks only the segments that were not (those RRT-Connect produced at its
coarser resolution). The check done is the same function on the same
samples; it is just not repeated.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from functools import lru_cache
from typing import TYPE_CHECKING

import numpy as np
import pinocchio as pin

from app.robot.batch_fk import ChainFK, is_z_chain

if TYPE_CHECKING:
    from app.robot.model import ArmModel  # pinocchio: imported only to type

Validity = Callable[[np.ndarray], bool]
FirstInvalid = Callable[[np.ndarray], int]
"""Index of the first invalid row of an (N, 7) batch, -1 if none (``CollisionChecker.first_invalid``)."""
GripperPosition = Callable[[np.ndarray], np.ndarray]


@dataclass(frozen=True)
class RecheckSettings:
    """Density of the final check: 0.01 rad and 1 cm between checked samples."""

    max_step_rad: float = 0.01
    """Largest joint change between consecutive checked configurations [rad] (max-norm)."""
    max_gripper_step_m: float = 0.01
    """Largest gripper displacement between consecutive checked configurations [m]."""


@dataclass(frozen=True)
class RecheckResult:
    """Outcome of checking a whole path."""

    ok: bool
    """Every sample of every segment is valid."""
    checks: int
    """Configurations checked."""
    bad_segment: int = -1
    """Index of the first failing segment (-1 when ok)."""
    bad_q: np.ndarray | None = None
    """(7,) first invalid configuration found [rad], when not ok."""


class GripperFK:
    """Gripper position [m] of an ``ArmModel`` in the arm's base frame: at q (7,), or at many (N, 7).

    Only distances between gripper positions matter here, and the base is rigidly placed in
    world, so the base frame will do. One configuration through pinocchio costs ~1.6 us (a third
    of ``ArmModel.gripper_se3``); :meth:`many` composes the chain in numpy for a whole batch
    (:class:`app.robot.batch_fk.ChainFK`, ~0.5 us a configuration): the dense check samples
    hundreds per segment.
    """

    def __init__(self, arm_model: ArmModel):
        model = arm_model.model
        self._model, self._data = model, model.createData()
        self._fid = arm_model.gripper_frame_id
        frame = model.frames[self._fid]
        chain = is_z_chain(model) and frame.parentJoint == model.njoints - 1
        self._chain = ChainFK(model) if chain else None
        self._tip = frame.placement.translation.copy()

    def __call__(self, q: np.ndarray) -> np.ndarray:
        pin.forwardKinematics(self._model, self._data, q)
        return np.array(pin.updateFramePlacement(self._model, self._data, self._fid).translation)

    def many(self, Q: np.ndarray) -> np.ndarray:
        """(N, 3) gripper positions at the rows of Q (N, 7), the same as calling on each row."""
        if self._chain is None:
            return np.array([self(q) for q in Q])
        return ChainFK.points(self._chain.placements(Q)[-1], self._tip[None])[:, :, 0]


def gripper_position_fn(arm_model: ArmModel) -> GripperFK:
    """The gripper position of an ``ArmModel`` at q, in the arm's base frame (:class:`GripperFK`)."""
    return GripperFK(arm_model)


PROBES = 8
"""Dense sample counts are multiples of this, and a segment's samples at s = k / PROBES are checked
first, before the others are even computed (they need no forward kinematics): a colliding segment
usually fails on one of them (the planner's colliding segments have long colliding stretches)."""


def segment_samples(
    qa: np.ndarray,
    qb: np.ndarray,
    gripper_position: GripperPosition,
    settings: RecheckSettings,
    multiple: int = 1,
) -> np.ndarray:
    """(N + 1, 7) configurations from qa to qb (both included) meeting both step bounds.

    Sample i is at s = i / N exactly (N a multiple of ``multiple``), so the sample at
    i = k * N / m is ``qa + (k / m) * (qb - qa)`` to the last bit.
    """
    d = np.asarray(qb, dtype=float) - np.asarray(qa, dtype=float)
    n = max(1, int(np.ceil(np.max(np.abs(d)) / settings.max_step_rad - 1e-9)))
    for _ in range(8):
        n = -(-n // multiple) * multiple
        s = np.arange(n + 1) / n
        Q = qa + s[:, None] * d
        many = getattr(gripper_position, "many", None)
        P = many(Q) if many is not None else np.array([gripper_position(q) for q in Q])
        worst = float(np.max(np.linalg.norm(np.diff(P, axis=0), axis=1)))
        if worst <= settings.max_gripper_step_m:
            return np.asarray(Q)
        n = int(np.ceil(n * worst / settings.max_gripper_step_m * 1.05)) + 1
    raise AssertionError("gripper step bound not met after refinement")  # FK is smooth: unreachable


@lru_cache(maxsize=1024)
def coarse_to_fine(n: int) -> np.ndarray:
    """Indices 0..n, the endpoints first and then every 2^k-th sample, halving k (read-only, cached)."""
    seen = np.zeros(n + 1, dtype=bool)
    order = [0, n] if n > 0 else [0]
    seen[order] = True
    stride = 1 << max(0, (n - 1).bit_length())
    while stride >= 1:
        idx = np.arange(stride, n, stride)
        new = idx[~seen[idx]]
        seen[new] = True
        order.extend(new.tolist())
        stride //= 2
    out = np.array(order, dtype=int)
    out.setflags(write=False)
    return out


_PROBE_S = np.array([1.0, *(coarse_to_fine(PROBES)[2:] / PROBES)])  # the end, then k / PROBES coarse to fine


def check_segment(
    qa: np.ndarray,
    qb: np.ndarray,
    is_valid: Validity,
    gripper_position: GripperPosition,
    settings: RecheckSettings,
    skip_start: bool = False,
    first_invalid: FirstInvalid | None = None,
) -> tuple[bool, int, np.ndarray | None]:
    """(free, checks made, first invalid q) of the segment qa -> qb at the dense resolution.

    Order: the start (unless ``skip_start``), the end, the probes at s = k / ``PROBES``, then
    the other dense samples coarse to fine; every dense sample is checked once.
    ``first_invalid``: the same validity for a batch (checked in the same order).
    """
    qa, qb = np.asarray(qa, dtype=float), np.asarray(qb, dtype=float)
    d = qb - qa
    head = qa + _PROBE_S[:, None] * d
    if not skip_start:
        head = np.vstack([qa, head])
    free, checks, bad = _first_free(head, is_valid, first_invalid)
    if not free:
        return False, checks, bad
    Q = segment_samples(qa, qb, gripper_position, settings, multiple=PROBES)
    n = len(Q) - 1
    order = coarse_to_fine(n)
    rest = order[order % (n // PROBES) != 0]  # the start, the end and the probes are checked
    free, more, bad = _first_free(Q[rest], is_valid, first_invalid)
    return free, checks + more, bad


def _first_free(
    Q: np.ndarray, is_valid: Validity, first_invalid: FirstInvalid | None
) -> tuple[bool, int, np.ndarray | None]:
    """(all valid, checks made, first invalid row) of the rows of Q, in order."""
    if first_invalid is not None:
        k = first_invalid(Q)
        return (True, len(Q), None) if k < 0 else (False, k + 1, Q[k])
    for i, q in enumerate(Q):
        if not is_valid(q):
            return False, i + 1, q
    return True, len(Q), None


def dense_recheck(
    path: np.ndarray,
    is_valid: Validity,
    gripper_position: GripperPosition,
    settings: RecheckSettings = RecheckSettings(),
) -> RecheckResult:
    """Check every segment of a (K, 7) path densely; a single waypoint is checked alone."""
    path = np.asarray(path, dtype=float)
    if len(path) == 1:
        ok = bool(is_valid(path[0]))
        return RecheckResult(ok, 1, -1 if ok else 0, None if ok else path[0].copy())
    total = 0
    for k in range(len(path) - 1):
        free, n, bad = check_segment(
            path[k], path[k + 1], is_valid, gripper_position, settings, skip_start=k > 0
        )
        total += n
        if not free:
            return RecheckResult(False, total, k, bad)
    return RecheckResult(True, total)


class SegmentChecker:
    """Dense segment checks for one arm in one environment, each segment checked at most once."""

    def __init__(
        self,
        is_valid: Validity,
        gripper_position: GripperPosition,
        settings: RecheckSettings,
        first_invalid: FirstInvalid | None = None,
    ):
        self.is_valid = is_valid
        self.first_invalid = first_invalid
        """The batch form of ``is_valid`` (same answers, faster), used when given."""
        self.gripper_position = gripper_position
        self.settings = settings
        self._known: dict[bytes, np.ndarray | None] = {}  # segment -> None (free) or an invalid q
        self.checks = 0
        """Configurations checked so far."""
        self.reused = 0
        """Segments answered from an earlier check of the same segment."""

    def _check(self, qa: np.ndarray, qb: np.ndarray) -> np.ndarray | None:
        ab, ba = qa.tobytes() + qb.tobytes(), qb.tobytes() + qa.tobytes()
        key = min(ab, ba)  # a segment and its reverse are the same configurations
        if key in self._known:
            self.reused += 1
            return self._known[key]
        free, n, bad = check_segment(
            qa, qb, self.is_valid, self.gripper_position, self.settings, first_invalid=self.first_invalid
        )
        self.checks += n
        self._known[key] = None if free else bad
        return self._known[key]

    def segment_free(self, qa: np.ndarray, qb: np.ndarray) -> bool:
        return self._check(np.asarray(qa, dtype=float), np.asarray(qb, dtype=float)) is None

    def recheck(self, path: np.ndarray) -> RecheckResult:
        """:func:`dense_recheck` of a (K >= 2, 7) path, reusing segments already checked."""
        path = np.asarray(path, dtype=float)
        n0 = self.checks
        for k in range(len(path) - 1):
            bad = self._check(path[k], path[k + 1])
            if bad is not None:
                return RecheckResult(False, self.checks - n0, k, bad)
        return RecheckResult(True, self.checks - n0)
