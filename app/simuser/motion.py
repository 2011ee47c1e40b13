"""The simulated user's posture as a state vector, moved along min-jerk segments.

State vector (``STATE_SIZE`` = 11): placement ``x, y`` [m] and ``yaw`` [rad],
``dz`` [m] (knees bent < 0, on the toes > 0), then the left and the right
arm's flexion, abduction, elbow [rad] (``app.body.person.ArmPose``), then
``lean`` [rad], the trunk pitched forwards about the hips (> 0).

A :class:`Timeline` is a piecewise trajectory of that vector: each segment
moves from one state to another along a straight line in state space with the
minimum-jerk time law s(tau) = 10 tau^3 - 15 tau^4 + 6 tau^5 (Flash & Hogan
1985, the classic model of smooth voluntary point-to-point motion; zero
velocity and acceleration at both ends, peak speed 1.875 x mean). A new segment
starts from wherever the timeline is at its start time and replaces every
later one, so a person interrupted mid-move carries on from where they are.
Evaluation is vectorised over many times at once.
"""

from __future__ import annotations

import bisect
import math

import numpy as np

from app.body.person import ArmPose, Placement, arm_angles

STATE_SIZE = 11
X, Y, YAW, DZ = 0, 1, 2, 3
ARM_SLICE = {"left": slice(4, 7), "right": slice(7, 10)}
ARMS = slice(4, 10)
LEAN = 10
FLEXION = {"left": 4, "right": 7}


def make_state(
    placement: Placement, left: ArmPose, right: ArmPose, dz: float = 0.0, lean: float = 0.0
) -> np.ndarray:
    s = np.empty(STATE_SIZE)
    s[:4] = (placement.x, placement.y, placement.yaw, dz)
    s[LEAN] = lean
    s[ARM_SLICE["left"]] = arm_angles(left)
    s[ARM_SLICE["right"]] = arm_angles(right)
    return s


def placement_of(state: np.ndarray) -> Placement:
    return Placement(float(state[X]), float(state[Y]), float(state[YAW]))


def arm_of(state: np.ndarray, side: str) -> ArmPose:
    return ArmPose(*map(float, state[ARM_SLICE[side]]))


def min_jerk(tau: np.ndarray) -> np.ndarray:
    """Minimum-jerk progress s in [0, 1] for normalised time tau (clipped to [0, 1])."""
    t = np.clip(tau, 0.0, 1.0)
    value: np.ndarray = t * t * t * (10.0 + t * (-15.0 + 6.0 * t))
    return value


class Timeline:
    """Piecewise min-jerk trajectory of a state vector (see the module docstring).

    Segments are kept in Python lists (there are few) so that the scalar
    queries asked every tick (:meth:`at`, :meth:`moving`) cost a few
    microseconds; :meth:`values` is vectorised over many times.
    """

    def __init__(self, initial: np.ndarray) -> None:
        self._initial = np.array(initial, dtype=float)
        self._t0: list[float] = []
        self._t1: list[float] = []
        self._from: list[np.ndarray] = []
        self._to: list[np.ndarray] = []
        self._moves: list[bool] = []  # the segment changes the state

    def add(self, t_start: float, duration: float, target: np.ndarray) -> None:
        """Move to ``target`` over [t_start, t_start + duration]; later segments are dropped."""
        start = self.at(t_start)
        n = bisect.bisect_left(self._t0, t_start)  # keep segments that started before t_start
        del self._t0[n:], self._t1[n:], self._from[n:], self._to[n:], self._moves[n:]
        target = np.array(target, dtype=float)
        self._t0.append(float(t_start))
        self._t1.append(float(t_start) + max(float(duration), 1e-6))
        self._from.append(start)
        self._to.append(target)
        self._moves.append(bool(np.any(target != start)))

    def jump(self, t: float, state: np.ndarray) -> None:
        """Be at ``state`` from time t on (an instantaneous change)."""
        self.add(t, 1e-6, state)

    def _index(self, t: float) -> int:
        """The segment under way (or last finished) at t; -1 before the first."""
        return bisect.bisect_right(self._t0, t) - 1

    def values(self, ts: np.ndarray) -> np.ndarray:
        """(N, STATE_SIZE) states at the times ``ts`` (N,)."""
        ts = np.asarray(ts, dtype=float)
        if not self._t0:
            return np.broadcast_to(self._initial, (ts.size, self._initial.size)).copy()
        i = np.searchsorted(np.array(self._t0), ts, side="right") - 1
        before = i < 0
        i = np.maximum(i, 0)
        t0, t1 = np.array(self._t0)[i], np.array(self._t1)[i]
        start, end = np.array(self._from)[i], np.array(self._to)[i]
        out: np.ndarray = start + (end - start) * min_jerk((ts - t0) / (t1 - t0))[:, None]
        if before.any():
            out[before] = self._initial
        return out

    def at(self, t: float) -> np.ndarray:
        """(STATE_SIZE,) state at time t."""
        i = self._index(t)
        if i < 0:
            return self._initial.copy()
        if t >= self._t1[i] or not self._moves[i]:
            return self._to[i].copy()
        tau = (t - self._t0[i]) / (self._t1[i] - self._t0[i])
        s = tau * tau * tau * (10.0 + tau * (-15.0 + 6.0 * tau))
        value: np.ndarray = self._from[i] + (self._to[i] - self._from[i]) * s
        return value

    def rate(self, t: float) -> np.ndarray:
        """(STATE_SIZE,) time derivative of the state at t [unit/s]."""
        i = self._index(t)
        if i < 0 or t >= self._t1[i] or not self._moves[i]:
            return np.zeros_like(self._initial)
        T = self._t1[i] - self._t0[i]
        tau = (t - self._t0[i]) / T
        ds = 30.0 * tau * tau * (1.0 - tau) ** 2 / T  # d/dt of the min-jerk progress
        value: np.ndarray = (self._to[i] - self._from[i]) * ds
        return value

    def end_state(self) -> np.ndarray:
        """Where the timeline rests once every segment is done."""
        return self._to[-1].copy() if self._t0 else self._initial.copy()

    def moving(self, t: float) -> bool:
        """True while a segment that changes the state is under way at t."""
        i = self._index(t)
        return i >= 0 and t < self._t1[i] and self._moves[i]

    def busy_until(self) -> float:
        """End time [s] of the last segment (-inf when there is none)."""
        return self._t1[-1] if self._t0 else -math.inf

    def static_between(self, ta: float, tb: float) -> bool:
        """True when no segment changes the state anywhere in [ta, tb]."""
        return not any(
            m and t0 <= tb and t1 > ta for t0, t1, m in zip(self._t0, self._t1, self._moves, strict=True)
        )

    def prune(self, t: float) -> None:
        """Forget segments that ended before the one under way at t (keeps memory bounded)."""
        i = self._index(t)
        if i > 0:
            self._initial = self._to[i - 1].copy()
            del self._t0[:i], self._t1[:i], self._from[:i], self._to[:i], self._moves[:i]
