"""Pose selection: a new placement for the user from P and the active constraints.

Two policies (DESIGN section 7):

- ``paper``: uniform among the placements of P that satisfy every active
  constraint (paper section 3.4).
- ``fewest-requests`` (default): the placement that needs the fewest
  repositioning requests (axes x, y, yaw beyond the request tolerance), then
  the least travel, among *robust* placements of P (feasible with all lattice
  neighbours) that keep a margin from every active constraint's bound; the
  margins fall away one by one when nothing would be left with them.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Literal, cast, get_args

import numpy as np

from app.errors import UnknownNameError
from app.feasible.placements import FeasibleSet
from app.learning.constraints import Constraint

Policy = Literal["paper", "fewest-requests"]
POLICIES: tuple[str, ...] = get_args(Policy)


def as_policy(name: str) -> Policy:
    """``name`` as a pose-selection policy; an unknown one raises with the valid names."""
    if name not in POLICIES:
        raise UnknownNameError("pose-selection policy", name, POLICIES)
    return cast(Policy, name)


@dataclass(frozen=True)
class SelectionSettings:
    policy: Policy = "fewest-requests"
    margin_m: float = 0.04  # [m] kept from a constraint's bound on x, y, z
    margin_rad: float = 0.08  # [rad] kept from a constraint's bound on yaw
    skip_m: float = 0.05  # [m] an axis this close to the target needs no request
    skip_rad: float = 0.09  # [rad] (about 5 degrees), likewise for yaw
    yaw_travel_weight: float = 0.3  # [m/rad] turning counted as travel

    def __post_init__(self) -> None:
        as_policy(self.policy)


@dataclass(frozen=True)
class Selection:
    """The outcome of one pose selection (Algorithm 1 line 6)."""

    placement: tuple[float, float, float] | None
    """[x, y, yaw] chosen, or None when no placement satisfies the active constraints."""
    candidates: int
    """Placements of P that satisfy the active constraints."""
    requests: int = 0
    """Axes needing a request to get there (fewest-requests; informative for paper)."""
    travel: float = 0.0
    notes: tuple[str, ...] = field(default_factory=tuple)


def constraint_mask(
    P: FeasibleSet, constraints: Sequence[Constraint], margins: bool, settings: SelectionSettings
) -> np.ndarray:
    """(N,) candidates whose part values satisfy every constraint (optionally with a margin)."""
    mask = np.ones(len(P.placements), dtype=bool)
    for c in constraints:
        v = P.values(c.part, c.axis)
        m = (settings.margin_rad if c.axis == "yaw" else settings.margin_m) if margins else 0.0
        mask &= (v > c.bound + m) if c.op == ">" else (v < c.bound - m)
    return mask


def near_any(
    P: FeasibleSet, placements: Sequence[Sequence[float]], settings: SelectionSettings
) -> np.ndarray:
    """(N,) candidates within the request tolerance (skip_m, skip_rad) of any of ``placements``."""
    near = np.zeros(len(P.placements), dtype=bool)
    for p in placements:
        d = np.abs(P.placements - np.asarray(p, dtype=float))
        d[:, 2] = np.abs((d[:, 2] + np.pi) % (2 * np.pi) - np.pi)
        near |= (d[:, 0] <= settings.skip_m) & (d[:, 1] <= settings.skip_m) & (d[:, 2] <= settings.skip_rad)
    return near


def request_count(
    P: FeasibleSet, current: np.ndarray, settings: SelectionSettings
) -> tuple[np.ndarray, np.ndarray]:
    """Requests needed (axes beyond the skip tolerance) and travel from ``current`` to each candidate."""
    d = P.placements - current
    d[:, 2] = (d[:, 2] + np.pi) % (2 * np.pi) - np.pi
    ad = np.abs(d)
    n = (
        (ad[:, 0] > settings.skip_m).astype(int)
        + (ad[:, 1] > settings.skip_m)
        + (ad[:, 2] > settings.skip_rad)
    )
    travel = ad[:, 0] + ad[:, 1] + settings.yaw_travel_weight * ad[:, 2]
    return n, travel


def select_placement(
    P: FeasibleSet,
    current: Sequence[float],
    active: Sequence[Constraint],
    settings: SelectionSettings,
    rng: np.random.Generator,
    excluded: Sequence[Sequence[float]] = (),
) -> Selection:
    """Choose where to ask the user to go; ``current`` is their [x, y, yaw] now.

    ``excluded`` placements (where this episode's planner already failed) rule out
    the candidates within the request tolerance of them.
    """
    cur = np.asarray(current, dtype=float)
    satisfying = P.feasible & constraint_mask(P, active, False, settings) & ~near_any(P, excluded, settings)
    n_sat = int(satisfying.sum())
    if n_sat == 0:
        return Selection(None, 0, notes=("no placement of P satisfies the active constraints",))
    n_req, travel = request_count(P, cur, settings)
    if settings.policy == "paper":
        i = int(rng.choice(np.flatnonzero(satisfying)))
        return Selection(_placement(P, i), n_sat, int(n_req[i]), float(travel[i]))
    notes: list[str] = []
    pool = satisfying & P.robust & constraint_mask(P, active, True, settings)
    if not pool.any():
        pool = satisfying & P.robust
        notes.append("no robust placement keeps the margin from the constraints: margin dropped")
    if not pool.any():
        pool = satisfying
        notes.append("no robust placement satisfies the constraints: using any feasible one")
    idx = np.flatnonzero(pool)
    order = np.lexsort((travel[idx], n_req[idx]))  # fewest requests first, then least travel
    i = int(idx[order[0]])
    return Selection(_placement(P, i), n_sat, int(n_req[i]), float(travel[i]), tuple(notes))


def _placement(P: FeasibleSet, i: int) -> tuple[float, float, float]:
    x, y, yaw = map(float, P.placements[i])
    return x, y, yaw
