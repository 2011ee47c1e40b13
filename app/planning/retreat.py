"""Backing the gripper out of the person's padded model before a plan (issue 12).

A gripper that holds a garment at the person (a sleeve at the elbow) is left
where its last goal put it; when the person then comes closer (asked to, or
swaying), the start of the next plan lies inside the person's padded model
(the capsule body grown by its safety margin) and every plan from there is
refused, however often the person is asked to move. The planner then backs
the gripper out first, only when all of this holds:

- every contact at the start is one of the gripper's own objects (base,
  fingers: what holds the garment) with the person's grid; the robot itself,
  the other arm or another link of the arm: refused as before;
- that contact lies within the person's margin of their true body (the
  request's ``body_grid`` grown by ``margin_m``), not elsewhere in the grid
  (the wheelchair's model): refused as before;
- the start is clear of the true body itself (the margin is eaten, not the
  person).

The retreat is a straight line of the gripper, orientation kept (damped
least squares on the arm's Jacobian), directly away from the true body's
voxels near the gripper (along the line the margin was crossed: the sleeve
slides back along the arm and stays on it), in steps of ``step_m``, at most
``max_m``. Every step is checked densely against the true body (no margin:
the audit's model) with the robot's own objects, and, while still inside the
padded model, touches it only with the gripper within the person's margin;
it ends at the first configuration clear of the padded model. The planner
then plans onwards from there as for any request.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from app.body.capsules import DEFAULT_MARGIN
from app.robot.collision import PERSON, CollisionChecker, gripper_touch_links
from app.robot.model import ArmModel


@dataclass(frozen=True)
class RetreatSettings:
    """How far and how finely the gripper may back out of the person's padded model."""

    step_m: float = 0.01
    """Gripper motion per retreat step [m]."""
    max_m: float = 0.10
    """Longest retreat [m]: twice the margin; a start deeper in is not backed out."""
    margin_m: float = DEFAULT_MARGIN
    """The padded model's safety margin around the true body [m] (``app.body.capsules``)."""
    near_m: float = 0.15
    """True-body voxels within this of the gripper give the direction away from the body [m]."""


@dataclass(frozen=True)
class Retreat:
    """A retreat's joint path (start first), or why there is none (``path`` None)."""

    path: np.ndarray | None
    reason: str
    length_m: float = 0.0


def retreat(
    arm: ArmModel,
    grid: CollisionChecker,
    body: CollisionChecker,
    near: CollisionChecker,
    q_start: np.ndarray,
    start_pairs: list[tuple[str, str]],
    body_points: np.ndarray,
    segment_free: Callable[[np.ndarray, np.ndarray], bool],
    settings: RetreatSettings = RetreatSettings(),
) -> Retreat:
    """Back the gripper out of ``grid``'s model.

    Checkers set to: the padded model (``grid``); the true body (``body``); the true body grown
    by the margin and the padding (``near``). ``start_pairs``: the start's contacts with the
    unpadded model; ``segment_free``: the dense check on ``body``.
    """
    touch = set(gripper_touch_links(arm.arm))
    if not start_pairs or any(b != PERSON or a not in touch for a, b in start_pairs):
        names = ", ".join("/".join(p) for p in start_pairs[:4])
        return Retreat(None, f"the start configuration is in collision ({names})")
    if not _in_margin(grid, near, q_start):
        return Retreat(None, "the start configuration is in collision (with the wheelchair's model)")
    if not body.is_valid(q_start):
        return Retreat(None, "the start configuration touches the person's body itself: not backed out")
    g0 = arm.gripper_pose(q_start).position
    close = body_points[np.linalg.norm(body_points - g0, axis=1) < settings.near_m]
    away = g0 - close.mean(axis=0) if len(close) else np.zeros(3)
    if np.linalg.norm(away) < 1e-6:
        return Retreat(None, "no direction away from the person's body at the gripper")
    away /= np.linalg.norm(away)
    path = [np.array(q_start, dtype=float)]
    for k in range(1, math.floor(settings.max_m / settings.step_m + 1e-9) + 1):
        q = _cartesian_step(arm, path[-1], g0 + away * settings.step_m * k)
        if q is None or not segment_free(path[-1], q):
            return Retreat(None, f"backing out, the arm would touch the body or itself {k} cm out")
        path.append(q)
        if grid.is_valid(q):
            return Retreat(np.array(path), "", settings.step_m * k)
        if not _in_margin(grid, near, q):
            return Retreat(None, "backing out, the arm would enter another obstacle's model")
    return Retreat(None, f"still inside the person's padded model {settings.max_m * 100:.0f} cm out")


def _in_margin(grid: CollisionChecker, near: CollisionChecker, q: np.ndarray) -> bool:
    """Every contact with the padded model is within the person's margin (not the wheelchair's)."""
    return set(grid.collisions(q)) <= set(near.collisions(q))


def _cartesian_step(arm: ArmModel, q: np.ndarray, target: np.ndarray, iters: int = 20) -> np.ndarray | None:
    """q moved so that the gripper is at ``target`` (world) with q's orientation kept, or None."""
    M0 = arm.gripper_se3(q)
    goal = pin.SE3(M0.rotation, np.asarray(target, dtype=float))
    R_base = arm.T_world_base.rotation  # the base's axes: the Jacobian's frame
    x = np.array(q, dtype=float)
    for _ in range(iters):
        M = arm.gripper_se3(x)
        err = np.concatenate([goal.translation - M.translation, pin.log3(goal.rotation @ M.rotation.T)])
        if np.linalg.norm(err[:3]) < 1e-4 and np.linalg.norm(err[3:]) < 1e-3:
            return x if arm.within_limits(x) else None
        J = pin.computeFrameJacobian(arm.model, arm.data, x, arm.gripper_frame_id, pin.LOCAL_WORLD_ALIGNED)
        e = np.concatenate([R_base.T @ err[:3], R_base.T @ err[3:]])
        dx = J.T @ np.linalg.solve(J @ J.T + 1e-4 * np.eye(6), e)
        x = np.clip(x + dx, arm.lower, arm.upper)
    return None
