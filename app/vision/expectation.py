"""verify_expectation: is each body part where a request expected it? (paper 3.1, 3.4)

Per expected part, per dimension of the pose (x, y, z, qx, qy, qz, qw): the
error is actual - expected, the actual quaternion first sign-aligned with the
expected one (q == -q); a dimension is within when |error| <= its tolerance.
A part meets its expectation when all 7 dimensions are within; the result
is met when every expected part is.

``shortfall`` tells the learner which constraint axis fell short and by how
much: for each of x, y, z outside its tolerance, expected - actual [m]
(how much further the part had to go along +axis), and for yaw, when any
quaternion dimension is outside, wrap(expected yaw - actual yaw) [rad].
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from app.body.parts import BodyPartPose, BodyState
from app.errors import InvalidInputError, UnknownNameError
from app.requests import Expectation


@dataclass(frozen=True)
class PartCheck:
    """One body part compared with its expected pose."""

    met: bool
    """All 7 dimensions within tolerance."""
    errors: np.ndarray
    """(7,) actual - expected: x, y, z [m], qx, qy, qz, qw (sign-aligned)."""
    within: np.ndarray
    """(7,) bools: |error| <= tolerance per dimension."""
    shortfall: dict[str, float]
    """axis -> expected - actual, for the axes (x, y, z [m], yaw [rad]) that missed."""


@dataclass(frozen=True)
class ExpectationResult:
    """verify_expectation's answer: overall and per body part."""

    met: bool
    """Every expected part met its expectation."""
    parts: dict[str, PartCheck]
    """part name -> its check, for each expected part."""

    def failed_parts(self) -> list[str]:
        return [p for p, c in self.parts.items() if not c.met]


def verify_expectation(
    expected: Sequence[Expectation], actual: BodyState, tolerances: np.ndarray | None = None
) -> ExpectationResult:
    """Compare the actual body state with every expectation.

    ``tolerances`` overrides the expectations' own: (7,) for all of them or
    (len(expected), 7), one row each.
    """
    tol = _tolerances(expected, tolerances)
    parts: dict[str, PartCheck] = {}
    for e, t in zip(expected, tol, strict=True):
        if e.part in parts:
            raise InvalidInputError(f"two expectations for body part {e.part!r}; give one per part")
        if e.part not in actual.parts:
            raise UnknownNameError("body part in the body state", e.part, tuple(actual.parts))
        parts[e.part] = _check(e, actual.parts[e.part], t)
    return ExpectationResult(all(c.met for c in parts.values()), parts)


def _tolerances(expected: Sequence[Expectation], tolerances: np.ndarray | None) -> list[np.ndarray]:
    if tolerances is None:
        return [e.tolerance for e in expected]
    tol = np.asarray(tolerances, dtype=float)
    if tol.shape == (7,):
        tol = np.broadcast_to(tol, (len(expected), 7))
    if tol.shape != (len(expected), 7) or not np.all(np.isfinite(tol)) or np.any(tol <= 0):
        raise InvalidInputError(
            f"tolerances must be 7 positive numbers or one row of 7 per expectation; got shape {tol.shape}"
        )
    return list(tol)


def _check(e: Expectation, actual: BodyPartPose, tol: np.ndarray) -> PartCheck:
    exp = e.expected.pose.as_list()
    act = actual.pose.as_list()
    if sum(a * b for a, b in zip(act[3:], exp[3:], strict=True)) < 0:  # q == -q
        act[3:] = [-v for v in act[3:]]
    err = [a - b for a, b in zip(act, exp, strict=True)]
    ok = [abs(v) <= t for v, t in zip(err, tol.tolist(), strict=True)]
    shortfall = {axis: -err[i] for i, axis in enumerate("xyz") if not ok[i]}
    if not all(ok[3:]):
        shortfall["yaw"] = _wrap(e.expected.yaw - actual.yaw)
    errors, within = np.array(err), np.array(ok)
    errors.setflags(write=False)
    within.setflags(write=False)
    return PartCheck(all(ok), errors, within, shortfall)


def _wrap(a: float) -> float:
    return (a + math.pi) % (2 * math.pi) - math.pi
