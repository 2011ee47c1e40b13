"""Expectations (paper sections 3.1 and 3.4): where a request expects a body part, and the checks.

An expectation e = <b, L, TOL> says where body part b should be once the user
stops after a request. This module is its one home: the value
(:class:`Expectation`), the vision's check (:func:`verify_expectation`) and
the learner's measure of a stop short on the request's axis
(:func:`shortfall`, :func:`fell_short`).

The check, per expected part and per pose dimension (x, y, z, qx, qy, qz,
qw): the error is actual - expected, the actual quaternion first sign-aligned
with the expected one (q == -q); a dimension is within when |error| <= its
tolerance. A part meets its expectation when all 7 dimensions are within; the
result is met when every expected part is. A check's ``shortfall`` tells which
axes missed and by how much: expected - actual for x, y, z [m] outside their
tolerance, and wrap(expected yaw - actual yaw) [rad] when any quaternion
dimension is outside.

The learner infers a constraint on a part only when the part fell short *on
the axis of the request*, in the direction asked, by more than the
expectation's tolerance on that axis (DESIGN section 3).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Protocol

import numpy as np

from app.body.parts import BodyPartName, BodyPartPose, BodyState
from app.errors import InvalidInputError, UnknownNameError
from app.frozen import ReadOnlyDict
from app.geometry import pose_tolerance, quat_align_sign, wrap_angle


class Asked(Protocol):
    """What the shortfall needs of a request (``app.requests.RepositioningRequest``, which holds
    its expectations: this module cannot import it back)."""

    @property
    def axis(self) -> str:
        """The constraint axis the action moves along: x, y, z or yaw."""

    @property
    def sign(self) -> float:
        """+1 when the action increases the axis' coordinate, -1 when it decreases it."""


@dataclass(frozen=True)
class Expectation:
    """e = <b, L, TOL>: where body part b should be once the user stops."""

    expected: BodyPartPose
    """L: the expected pose of the part, in world."""
    tolerance: np.ndarray
    """(7,) TOL for x, y, z [m] and qx, qy, qz, qw."""

    @property
    def part(self) -> BodyPartName:
        return self.expected.part

    def __post_init__(self) -> None:
        object.__setattr__(self, "tolerance", pose_tolerance(self.tolerance, "expectation tolerance"))


@dataclass(frozen=True)
class PartCheck:
    """One body part compared with its expected pose."""

    met: bool
    """All 7 dimensions within tolerance."""
    errors: np.ndarray
    """(7,) actual - expected: x, y, z [m], qx, qy, qz, qw (sign-aligned)."""
    within: np.ndarray
    """(7,) bools: |error| <= tolerance per dimension."""
    shortfall: Mapping[str, float]
    """axis -> expected - actual, for the axes (x, y, z [m], yaw [rad]) that missed."""


@dataclass(frozen=True)
class ExpectationResult:
    """verify_expectation's answer: overall and per body part."""

    met: bool
    """Every expected part met its expectation."""
    parts: Mapping[str, PartCheck]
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
    return ExpectationResult(all(c.met for c in parts.values()), ReadOnlyDict(parts))


def _tolerances(expected: Sequence[Expectation], tolerances: np.ndarray | None) -> list[np.ndarray]:
    if tolerances is None:
        return [e.tolerance for e in expected]
    tol = np.asarray(tolerances, dtype=float)
    if tol.shape == (7,):
        return [pose_tolerance(tol, "tolerances")] * len(expected)
    if tol.shape != (len(expected), 7):
        raise InvalidInputError(
            f"tolerances must be 7 positive numbers or one row of 7 per expectation; got shape {tol.shape}"
        )
    return [pose_tolerance(row, "each row of tolerances") for row in tol]


def _check(e: Expectation, actual: BodyPartPose, tol: np.ndarray) -> PartCheck:
    exp = e.expected.pose
    err = np.concatenate([actual.position - exp.position, quat_align_sign(actual.quat, exp.quat) - exp.quat])
    within = np.abs(err) <= tol
    shortfall = {axis: float(-err[i]) for i, axis in enumerate("xyz") if not within[i]}
    if not within[3:].all():
        shortfall["yaw"] = wrap_angle(e.expected.yaw - actual.yaw)
    err.setflags(write=False)
    within.setflags(write=False)
    return PartCheck(bool(within.all()), err, within, ReadOnlyDict(shortfall))


def axis_tolerance(tolerance: np.ndarray, axis: str) -> float:
    """An expectation's tolerance on a constraint axis: TOL_x/y/z [m]; for yaw the angle of TOL_qz [rad].

    A yaw turn of theta changes qz by sin(theta / 2), so a tolerance t on qz
    allows a yaw error of 2 asin(t).
    """
    if axis == "yaw":
        return float(2.0 * np.arcsin(min(1.0, float(tolerance[5]))))
    return float(tolerance["xyz".index(axis)])


def shortfall(request: Asked, expectation: Expectation, body: BodyState) -> float:
    """How far [m] or [rad] the part stopped before its expected value, along the direction asked.

    Positive: short of the expectation; negative: beyond it.
    """
    axis = request.axis
    d = expectation.expected.value(axis) - body.value(expectation.part, axis)
    if axis == "yaw":
        d = wrap_angle(d)
    return float(request.sign * d)


def fell_short(request: Asked, expectation: Expectation, body: BodyState) -> bool:
    """The part stopped short of its expectation on the request's axis, beyond tolerance."""
    return shortfall(request, expectation, body) > axis_tolerance(expectation.tolerance, request.axis)
