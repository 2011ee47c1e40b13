"""How far a simulated user can go: hidden limits, the robot in the way, the body's range.

A move is a straight line in state space (``app.simuser.motion``) from a
start to a target state. :func:`furthest_allowed` finds the largest fraction
of it the person can make without newly passing a hidden limit (checked on
the body-part values vision computes) or bringing the trunk, legs or
wheelchair closer than ``ROBOT_CLEARANCE_M`` to the robot's base axis. A
state already past a limit may stay there or improve, never get worse (an
operator can place the person anywhere).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from app.body.person import (
    ArmPose,
    PersonModel,
    placements_to_world,
    skeletons_person_frame,
    wheelchair,
)
from app.simuser import calibration as cal
from app.simuser.bodyview import part_values
from app.simuser.limits import Limit
from app.simuser.motion import ARM_SLICE, DZ, FLEXION, LEAN, STATE_SIZE, YAW, X, Y
from app.skeleton import JOINT_NAMES

_TRUNK_AND_LEGS = np.array([i for i, n in enumerate(JOINT_NAMES) if not n.endswith(("elbow", "hand"))])

# The body's own range of motion (not a hidden limit: every person has it).
DZ_RANGE = {False: (-0.25, 0.05), True: (-0.08, 0.04)}  # [m] standing: knees to toes; seated: slump
LEAN_RANGE = (0.0, np.radians(40.0))  # [rad] trunk pitched forwards at the hips (upright .. a deep lean)
FLEXION_RANGE = (0.0, np.radians(170.0))  # [rad] shoulder flexion (hanging .. overhead)
ABDUCTION_RANGE = (0.0, np.radians(170.0))
ELBOW_RANGE = (0.0, np.radians(145.0))

LIFTED_ELBOW = 0.15  # [rad] elbow of an arm raised on request: nearly straight (ArmPose's default)
_SAMPLES = 12  # along a move, before bisection
_BISECTIONS = 9  # 1 / 11 / 2^9: 0.1 mm of a 0.5 m move


@dataclass(frozen=True)
class Stop:
    """Where a move ends: the fraction made and what stopped it (None: nothing)."""

    fraction: float
    """In [0, 1]: 1 when the whole move is possible."""
    blocked_by: str | None
    """The limit (``"head.x > 0.9"``), ``"robot"`` or None."""


class BodyKinematics:
    """Joints of a person model in world for many states at once."""

    def __init__(self, model: PersonModel) -> None:
        self.model = model
        lo, hi = DZ_RANGE[model.seated]
        self.lo = np.full(STATE_SIZE, -np.inf)
        self.hi = np.full(STATE_SIZE, np.inf)
        self.lo[DZ], self.hi[DZ] = lo, hi
        self.lo[LEAN], self.hi[LEAN] = LEAN_RANGE
        for side in ("left", "right"):
            sl = ARM_SLICE[side]
            self.lo[sl] = (FLEXION_RANGE[0], ABDUCTION_RANGE[0], ELBOW_RANGE[0])
            self.hi[sl] = (FLEXION_RANGE[1], ABDUCTION_RANGE[1], ELBOW_RANGE[1])
        corners = []
        for centre, half in wheelchair().boxes if model.seated else ():
            c, h = np.array(centre), np.array(half)
            corners += [c + h * np.array([sx, sy, 0.0]) for sx in (-1, 1) for sy in (-1, 1)]
        self._chair = np.array(corners).reshape(-1, 3)

    def clamp(self, state: np.ndarray) -> np.ndarray:
        """The state within the body's range of motion."""
        value: np.ndarray = np.clip(state, self.lo, self.hi)
        return value

    def joints(self, states: np.ndarray) -> np.ndarray:
        """(N, 15, 3) world joints [m] of (N, STATE_SIZE) states."""
        s = np.atleast_2d(states)
        j = skeletons_person_frame(
            self.model, s[:, ARM_SLICE["left"]], s[:, ARM_SLICE["right"]], s[:, DZ], s[:, LEAN]
        )
        return placements_to_world(j, s[:, X], s[:, Y], s[:, YAW])

    def robot_distance(self, states: np.ndarray, joints: np.ndarray | None = None) -> np.ndarray:
        """(N,) smallest horizontal distance [m] of trunk, legs and wheelchair to the base axis."""
        s = np.atleast_2d(states)
        pts = (self.joints(s) if joints is None else joints)[:, _TRUNK_AND_LEGS]
        if len(self._chair):
            chair = placements_to_world(
                np.broadcast_to(self._chair, (len(s), *self._chair.shape)), *s[:, :3].T
            )
            pts = np.concatenate([pts, chair], axis=1)
        value: np.ndarray = np.min(np.hypot(pts[:, :, 0], pts[:, :, 1]), axis=1)
        return value


STOP_MARGIN = 1e-3  # [m] or [rad]: a person stops this much before a limit, not on it


def _excess(limits: tuple[Limit, ...], values: np.ndarray) -> np.ndarray:
    """(N, L) how far past each limit moved in by STOP_MARGIN, 0 when clear of it."""
    above = np.array([lim.op == ">" for lim in limits])
    bounds = np.array([lim.bound for lim in limits]) + np.where(above, STOP_MARGIN, -STOP_MARGIN)
    value: np.ndarray = np.where(above, np.maximum(0.0, bounds - values), np.maximum(0.0, values - bounds))
    return value


def furthest_allowed(
    kin: BodyKinematics, start: np.ndarray, target: np.ndarray, limits: tuple[Limit, ...]
) -> Stop:
    """The largest fraction of the move start -> target the person can make (see module doc)."""
    keys = tuple((lim.part, lim.axis) for lim in limits)

    def blocked(s: np.ndarray) -> tuple[np.ndarray, list[str | None]]:
        states = start + np.outer(s, target - start)
        joints = kin.joints(states)
        why: list[str | None] = [None] * len(s)
        bad = kin.robot_distance(states, joints) < min(cal.ROBOT_CLEARANCE_M, base_clear) - 1e-9
        for k in np.flatnonzero(bad):
            why[k] = "robot"
        if base_excess is not None:  # limits given
            ex = _excess(limits, part_values(joints, keys))
            over = ex > base_excess + 1e-6
            for k in np.flatnonzero(over.any(axis=1) & ~bad):
                why[k] = str(limits[int(np.argmax(over[k]))])
            bad = bad | over.any(axis=1)
        return bad, why

    base_clear = float(kin.robot_distance(start)[0])
    base_excess = _excess(limits, part_values(kin.joints(start), keys))[0] if limits else None
    s = np.linspace(0.0, 1.0, _SAMPLES)
    bad, why = blocked(s)
    if not bad.any():
        return Stop(1.0, None)
    k = int(np.argmax(bad))
    lo, hi, reason = s[k - 1] if k else 0.0, s[k], why[k]
    for _ in range(_BISECTIONS):
        mid = 0.5 * (lo + hi)
        b, w = blocked(np.array([mid]))
        if b[0]:
            hi, reason = mid, w[0]
        else:
            lo = mid
    return Stop(float(lo), reason)


def arm_state_for_height(kin: BodyKinematics, state: np.ndarray, side: str, dz: float) -> np.ndarray:
    """A state whose ``side`` arm part is ``dz`` [m] higher (lower if < 0), by shoulder flexion.

    Raising an arm forwards is how one lifts it for a sleeve or a strap: a
    person asked to raise an arm lifts it nearly straight (a forearm resting on
    an armrest is straightened to ``LIFTED_ELBOW``). The flexion is searched
    over the shoulder's range; if the height cannot be reached the arm goes as
    far as the range allows.
    """
    i = FLEXION[side]
    part = f"{side}_arm"
    flex = np.linspace(FLEXION_RANGE[0], FLEXION_RANGE[1], 96)
    goal = part_values(kin.joints(state), ((part, "z"),))[0, 0] + dz  # from where the arm is now
    if dz > 0:
        state = state.copy()
        state[i + 2] = min(state[i + 2], LIFTED_ELBOW)
    states = np.repeat(state[None], flex.size, axis=0)
    states[:, i] = flex
    z = part_values(kin.joints(states), ((part, "z"),))[:, 0]
    top = int(np.argmax(z))  # z rises with flexion up to the top, then falls: use the rising side
    zs, fs = z[: top + 1], flex[: top + 1]
    out = state.copy()
    out[i] = float(np.interp(goal, zs, fs)) if np.all(np.diff(zs) > 0) else fs[np.argmin(abs(zs - goal))]
    return out


def arm_pose_for_height(kin: BodyKinematics, state: np.ndarray, side: str, dz: float) -> ArmPose:
    s = arm_state_for_height(kin, state, side, dz)
    return ArmPose(*map(float, s[ARM_SLICE[side]]))


def head_state_for_height(kin: BodyKinematics, state: np.ndarray, dz: float) -> np.ndarray:
    """A state whose head is ``dz`` [m] higher (lower if < 0): the paper's up/down on the head.

    Asked to lower the head, a person first bends the knees (standing) or
    slumps (seated) within ``DZ_RANGE``, then leans the trunk forwards at the
    hips for the rest (``LEAN_RANGE``: a lean also brings the head forwards,
    which the request's expectation allows for). Asked to raise it, they undo
    a lean first, then straighten (or rise on the toes, sit up). As far as the
    body's range allows when the height cannot be reached.
    """
    out = kin.clamp(state)
    goal = part_values(kin.joints(out), (("head", "z"),))[0, 0] + dz
    for i in (DZ, LEAN) if dz < 0 else (LEAN, DZ):
        grid = np.linspace(kin.lo[i], kin.hi[i], 81)
        states = np.repeat(out[None], grid.size, axis=0)
        states[:, i] = grid
        z = part_values(kin.joints(states), (("head", "z"),))[:, 0]
        if z.min() <= goal <= z.max():  # z is monotonic in either coordinate over its range
            order = np.argsort(z)
            out[i] = float(np.interp(goal, z[order], grid[order]))
            break
        out[i] = grid[int(np.argmin(np.abs(z - goal)))]  # as far as this coordinate goes
    return out
