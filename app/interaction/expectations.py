"""How far a body part stopped from a request's expectation, along the request's axis.

The learner infers a constraint on a part only when the part fell short *on
the axis of the request*, in the direction asked, by more than the
expectation's tolerance on that axis (DESIGN section 3).
"""

from __future__ import annotations

import numpy as np

from app.body.parts import BodyState
from app.geometry import wrap_angle
from app.requests import ACTION_SIGN, Expectation, RepositioningRequest


def axis_tolerance(tolerance: np.ndarray, axis: str) -> float:
    """An expectation's tolerance on a constraint axis: TOL_x/y/z [m]; for yaw the angle of TOL_qz [rad].

    A yaw turn of theta changes qz by sin(theta / 2), so a tolerance t on qz
    allows a yaw error of 2 asin(t).
    """
    if axis == "yaw":
        return float(2.0 * np.arcsin(min(1.0, float(tolerance[5]))))
    return float(tolerance["xyz".index(axis)])


def shortfall(request: RepositioningRequest, expectation: Expectation, body: BodyState) -> float:
    """How far [m] or [rad] the part stopped before its expected value, along the direction asked.

    Positive: short of the expectation; negative: beyond it.
    """
    axis = request.axis
    d = expectation.expected.value(axis) - body.value(expectation.part, axis)
    if axis == "yaw":
        d = wrap_angle(d)
    return float(ACTION_SIGN[request.action] * d)


def fell_short(request: RepositioningRequest, expectation: Expectation, body: BodyState) -> bool:
    """The part stopped short of its expectation on the request's axis, beyond tolerance."""
    return shortfall(request, expectation, body) > axis_tolerance(expectation.tolerance, request.axis)
