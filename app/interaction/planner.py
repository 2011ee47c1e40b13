"""planInteractions (Algorithm 1 line 7): the requests that take the user to a new placement.

The paper's order (section 3.4): x first, then y, then z, then the rotation,
skipping every axis already within tolerance (the engine asks the heights
after the rotation: ``InteractionSettings.heights_after_turn``). x and y are asked of the whole
user (forwards/backwards/left/right on the torso); z of the parts that have a
height target (``up(0.2)`` on the left arm lifts only that arm, ``down(0.1)`` on
the head lowers only the head, by the knees and a lean); the rotation
of the whole user, about the vertical axis through the torso.

Each request carries expectations <b, L, TOL> for the parts it moves: the
torso moves every part, any other part only itself. The expected poses chain:
request k expects what the user should look like after requests 1..k, shifted
(or turned) from the current body. :func:`rebase_request` re-anchors a request
on the body where the user actually stopped, if the caller prefers that.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field

import numpy as np

from app.body.parts import BODY_PARTS, BodyPartPose, BodyState, check_part
from app.errors import InvalidInputError
from app.expectation import Expectation
from app.geometry import Pose, pose_tolerance, quat_from_yaw, quat_multiply, rot_z, wrap_angle
from app.interaction.both_arms import Step, join_arms
from app.interaction.phrasing import phrase
from app.requests import ACTION_AXIS, ACTION_SIGN, RepositioningRequest, check_action

DEFAULT_TOLERANCE = (0.06, 0.06, 0.06, 0.08, 0.08, 0.08, 0.08)
"""Expectation TOL: x, y, z [m] (a person places themselves to a few cm) and
qx..qw (0.08 on qz is about 9 degrees of yaw)."""


@dataclass(frozen=True)
class InteractionSettings:
    """When an axis needs a request, and how closely the user must comply."""

    skip_m: float = 0.05
    """[m] an x, y or z offset this small needs no request."""
    skip_rad: float = float(np.radians(5.0))
    """[rad] a yaw offset this small needs no request."""
    tolerance: tuple[float, ...] = field(default=DEFAULT_TOLERANCE)
    """(7,) expectation tolerance of every request."""
    heights_after_turn: bool = False
    """Ask the height targets (``z_targets``: an arm lifted, the head lowered) after the turn,
    not before it as the paper orders them. The engine does (:data:`POSTURE_LAST`): a height
    target is the posture the task is done in, which P checked at the new placement only.
    Lifted before the turn, while the person still faced the robot, a seated person's hand
    came within 0.4 m of the head camera and every frame was rejected (``out_of_range``)
    until the episode ended ``tracker_lost`` (the jacket sleeve for ``tall_wheelchair``)."""

    def __post_init__(self) -> None:
        if not (self.skip_m > 0 and self.skip_rad > 0):
            raise InvalidInputError(f"skip tolerances must be positive; got {self.skip_m}, {self.skip_rad}")
        pose_tolerance(self.tolerance, "expectation tolerance")


ARM_LIFT_XY_TOL_M = 0.3  # [m] an arm lifted by shoulder flexion also swings forwards (~0.1-0.2 m)


def arm_lift_tolerance(tol: np.ndarray) -> np.ndarray:
    """TOL of an up/down request on an arm: only the height is expected.

    A person lifts an arm by turning it at the shoulder (and straightening the
    elbow): its centre of mass also swings forwards and the arm's frame turns,
    neither of which the request asked for nor can be expected to a few cm.
    """
    out = np.array(tol, dtype=float)
    out[:2] = np.maximum(out[:2], ARM_LIFT_XY_TOL_M)
    out[3:] = 2.0  # any orientation (quaternion components lie in [-1, 1])
    return out


HEAD_LOWER_X_TOL_M = 0.35  # [m] a head lowered by a lean at the hips also comes forwards (~0.3 m for 15 cm)


def head_height_tolerance(tol: np.ndarray) -> np.ndarray:
    """TOL of an up/down request on the head: its height, and where it stays sideways.

    A person lowers the head by bending the knees (or slumping in a chair)
    and then leaning forwards at the hips (``app.simuser.reach``): a lean
    brings the head towards the robot and pitches it, neither of which the
    request asked for or can be expected to a few cm.
    """
    out = np.array(tol, dtype=float)
    out[0] = max(out[0], HEAD_LOWER_X_TOL_M)
    out[3:] = 2.0  # any orientation (quaternion components lie in [-1, 1])
    return out


POSTURE_LAST = InteractionSettings(heights_after_turn=True)
"""The engine's settings: the paper's order, the task's posture taken last (see the field)."""


def parts_moved(part: str) -> tuple[str, ...]:
    """The body parts a request on ``part`` moves: the torso carries every part."""
    return BODY_PARTS if check_part(part) == "torso" else (part,)


def current_placement(body: BodyState) -> tuple[float, float, float]:
    """(x, y, yaw) of the user: the torso's floor position and the user's yaw."""
    torso = body["torso"].position
    return float(torso[0]), float(torso[1]), float(body.user_yaw)


def expected_body(current: BodyState, action: str, amount: float, part: str = "torso") -> BodyState:
    """The body after ``action(amount)`` on ``part``: moved parts shifted or turned, others unchanged."""
    check_action(action)
    moved = parts_moved(part)
    delta = ACTION_SIGN[action] * amount
    axis = ACTION_AXIS[action]
    pivot = current["torso"].position if part == "torso" else current[part].position
    parts: dict[str, BodyPartPose] = {}
    for name, bp in current.parts.items():
        if name not in moved:
            parts[name] = bp
        elif axis == "yaw":
            p = pivot + rot_z(delta) @ (bp.position - pivot)
            parts[name] = BodyPartPose(bp.part, Pose(p, quat_multiply(quat_from_yaw(delta), bp.quat)))
        else:
            step = np.zeros(3)
            step["xyz".index(axis)] = delta
            parts[name] = BodyPartPose(bp.part, Pose(bp.position + step, bp.quat))
    turned = axis == "yaw" and part == "torso"
    user_yaw = wrap_angle(current.user_yaw + delta) if turned else current.user_yaw
    return BodyState(t=current.t, parts=parts, user_yaw=user_yaw)


def make_request(
    action: str,
    amount: float,
    part: str,
    current: BodyState,
    tolerance: Sequence[float] | np.ndarray = DEFAULT_TOLERANCE,
    also_parts: Sequence[str] = (),
) -> RepositioningRequest:
    """One request, ``action(amount)`` on ``part`` [m or rad], with expectations from ``current``.

    ``also_parts``: further parts the same action moves at once (both arms), each expected
    ``amount`` further along the action's axis, each with its own expectation."""
    if not (isinstance(amount, (int, float, np.floating)) and np.isfinite(amount) and amount > 0):
        raise InvalidInputError(
            f"request amount must be positive and finite ([m] for a move, [rad] for a turn); got {amount!r}"
        )
    after = expected_body(current, action, amount, part)
    for p in also_parts:
        after = expected_body(after, action, amount, p)
    tol = np.asarray(tolerance, dtype=float)
    if part.endswith("_arm") and ACTION_AXIS[check_action(action)] == "z":
        tol = arm_lift_tolerance(tol)
    elif part == "head" and ACTION_AXIS[check_action(action)] == "z":
        tol = head_height_tolerance(tol)
    moved = (*parts_moved(part), *also_parts)
    expectations = tuple(Expectation(after[p], tol) for p in moved)
    also = tuple(also_parts)
    words = phrase(action, amount, part, also)
    return RepositioningRequest(check_action(action), float(amount), part, expectations, words, also)


def rebase_request(request: RepositioningRequest, current: BodyState) -> RepositioningRequest:
    """The same request with expectations recomputed from ``current`` (where the user is now)."""
    tol = request.expectations[0].tolerance if request.expectations else DEFAULT_TOLERANCE
    return make_request(request.action, request.amount, request.part, current, tol, request.also_parts)


def plan_interactions(
    current: BodyState,
    target_placement: Sequence[float],
    placement: Sequence[float] | None = None,
    settings: InteractionSettings = InteractionSettings(),
    z_targets: Mapping[str, float] | None = None,
) -> tuple[RepositioningRequest, ...]:
    """Requests from the user's current placement to ``target_placement`` (x [m], y [m], yaw [rad]).

    ``placement`` is the current (x, y, yaw), derived from the torso if None;
    ``z_targets`` maps parts to wanted heights [m] (their z requests come
    after x and y, before the turn).
    """
    tx, ty, tyaw = _triple(target_placement, "target placement")
    cx, cy, cyaw = _triple(placement, "placement") if placement is not None else current_placement(current)
    steps: list[Step] = []
    for d, (neg, pos) in ((tx - cx, ("forwards", "backwards")), (ty - cy, ("left", "right"))):
        if abs(d) > settings.skip_m:
            steps.append((neg if d < 0 else pos, abs(d), "torso", ()))
    heights: list[Step] = []
    for part, z in (z_targets or {}).items():
        d = float(z) - current.value(part, "z")
        if abs(d) > settings.skip_m:
            heights.append(("down" if d < 0 else "up", abs(d), part, ()))
    heights = join_arms(heights, settings.skip_m)  # both arms to lift: one request, not two
    turn: list[Step] = []
    dyaw = wrap_angle(tyaw - cyaw)
    if abs(dyaw) > settings.skip_rad:
        turn.append(("turn_right" if dyaw < 0 else "turn_left", abs(dyaw), "torso", ()))
    steps += turn + heights if settings.heights_after_turn else heights + turn
    requests, body = [], current
    for action, amount, part, also in steps:
        r = make_request(action, amount, part, body, settings.tolerance, also)
        requests.append(r)
        for p in r.parts:
            body = expected_body(body, action, amount, p)
    return tuple(requests)


def _triple(v: Sequence[float], what: str) -> tuple[float, float, float]:
    a = np.asarray(v, dtype=float)
    if a.shape != (3,) or not np.all(np.isfinite(a)):
        raise InvalidInputError(f"{what} must be 3 finite numbers (x [m], y [m], yaw [rad]); got {v!r}")
    return float(a[0]), float(a[1]), float(a[2])
