"""Time parameterisation of a joint-space path within Baxter's velocity and acceleration limits.

The path is piecewise linear in joint space (what the planner checks). Each
segment ``q = q0 + s * delta``, s in [0, 1], is traversed rest to rest with a
trapezoidal (or triangular) profile of s: the largest path speed and
acceleration that keep every joint within ``speed_ratio`` times its limits.
Stopping at each waypoint is what makes the timed motion follow exactly the
path that was collision-checked (no blends cutting corners); simplified paths
have few waypoints, so it costs little time.

The profile of s is stored as phases of constant path acceleration, so the
trajectory can be sampled at any time and halted anywhere: :meth:`halt`
decelerates s on the current segment at the segment's allowed deceleration,
which stays on the checked path and always stops before the segment's end.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from app.errors import InvalidInputError

if TYPE_CHECKING:
    from app.robot.model import ArmModel  # pinocchio: imported only to type

_EPS = 1e-12


def _ro(values: object, dtype: type = float) -> np.ndarray:
    a: np.ndarray = np.array(values, dtype=dtype)
    a.setflags(write=False)
    return a


@dataclass(frozen=True)
class JointTrajectory:
    """A timed joint path: sample q(t), qd(t) at any t; halt smoothly on the path."""

    waypoints: np.ndarray
    """(K, 7) joint configurations [rad] the motion passes through (and rests at), K >= 1."""
    seg_q0: np.ndarray
    """(S, 7) start of each segment [rad]."""
    seg_delta: np.ndarray
    """(S, 7) joint displacement of each segment [rad] (q = q0 + s * delta, s in [0, 1])."""
    seg_acc: np.ndarray
    """(S,) largest path acceleration |s''| allowed on each segment [1/s^2]."""
    phase_t0: np.ndarray
    """(P,) start time [s] of each constant-acceleration phase, increasing (ends where the next begins)."""
    phase_seg: np.ndarray
    """(P,) segment index of each phase."""
    phase_s0: np.ndarray
    """(P,) path parameter at the phase start."""
    phase_v0: np.ndarray
    """(P,) path speed s' at the phase start [1/s]."""
    phase_a: np.ndarray
    """(P,) path acceleration s'' during the phase [1/s^2]."""
    duration: float
    """Time of the last phase's end [s]; the arm rests at ``end_q`` from then on."""
    velocity_limits: np.ndarray
    """(7,) joint speed limits this trajectory was timed with (already times the speed ratio) [rad/s]."""
    acceleration_limits: np.ndarray
    """(7,) joint acceleration limits used (already times the speed ratio) [rad/s^2]."""

    @property
    def start_q(self) -> np.ndarray:
        return np.asarray(self.waypoints[0])

    @property
    def end_q(self) -> np.ndarray:
        """(7,) where the arm rests at and after ``duration`` [rad]."""
        return np.asarray(self.waypoints[-1])

    def _state(self, t: float) -> tuple[int, float, float, float]:
        """(segment, s, s', s'') at time t in [0, duration)."""
        i = int(np.searchsorted(self.phase_t0, t, side="right")) - 1
        i = max(i, 0)
        tau = t - float(self.phase_t0[i])
        a = float(self.phase_a[i])
        v0 = float(self.phase_v0[i])
        s = float(self.phase_s0[i]) + v0 * tau + 0.5 * a * tau * tau
        v = v0 + a * tau
        return int(self.phase_seg[i]), min(max(s, 0.0), 1.0), max(v, 0.0), a

    def sample(self, t: float) -> tuple[np.ndarray, np.ndarray]:
        """Joint position [rad] and velocity [rad/s] at time t [s] (clamped to [0, duration])."""
        t = float(t)
        if not np.isfinite(t):
            raise InvalidInputError(f"trajectory sample time must be finite; got {t!r}")
        if len(self.phase_t0) == 0 or t >= self.duration:
            return self.end_q.copy(), np.zeros(7)
        k, s, v, _ = self._state(max(t, 0.0))
        return self.seg_q0[k] + s * self.seg_delta[k], v * self.seg_delta[k]

    def sample_many(self, ts: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(N, 7) positions and (N, 7) velocities at times ts (N,)."""
        ts = np.asarray(ts, dtype=float).reshape(-1)
        q, qd = np.zeros((len(ts), 7)), np.zeros((len(ts), 7))
        for i, t in enumerate(ts):
            q[i], qd[i] = self.sample(t)
        return q, qd

    def halt(self, t: float) -> JointTrajectory:
        """This trajectory up to time t, then a stop on the path at the segment's deceleration limit.

        The result keeps this trajectory's clock: it equals ``self`` on [0, t] and ends at rest at
        its own ``end_q`` (a valid start for re-planning). Halting after ``duration`` is a no-op.
        """
        t = float(t)
        if not np.isfinite(t):
            raise InvalidInputError(f"halt time must be finite; got {t!r}")
        if len(self.phase_t0) == 0 or t >= self.duration:
            return self
        t = max(t, 0.0)
        k, s, v, _ = self._state(t)
        keep = int(np.searchsorted(self.phase_t0, t, side="right"))  # phases started before t
        acc = float(self.seg_acc[k])
        t_stop = v / acc if v > _EPS else 0.0
        s_stop = min(s + 0.5 * v * t_stop, 1.0)
        q_stop = self.seg_q0[k] + s_stop * self.seg_delta[k]
        ph = [a[:keep] for a in (self.phase_t0, self.phase_seg, self.phase_s0, self.phase_v0, self.phase_a)]
        extra = ([t], [k], [s], [v], [-acc]) if t_stop > 0 else ([], [], [], [], [])
        t0, seg, s0, v0, a = (
            np.concatenate([p, np.array(e, dtype=p.dtype)]) for p, e in zip(ph, extra, strict=True)
        )
        return JointTrajectory(
            waypoints=_ro(np.vstack([self.waypoints[: k + 1], q_stop])),
            seg_q0=self.seg_q0,
            seg_delta=self.seg_delta,
            seg_acc=self.seg_acc,
            phase_t0=_ro(t0),
            phase_seg=_ro(seg, int),
            phase_s0=_ro(s0),
            phase_v0=_ro(v0),
            phase_a=_ro(a),
            duration=t + t_stop,
            velocity_limits=self.velocity_limits,
            acceleration_limits=self.acceleration_limits,
        )


def _dedupe(path: np.ndarray) -> np.ndarray:
    keep = [0] + [i for i in range(1, len(path)) if np.max(np.abs(path[i] - path[i - 1])) > 1e-9]
    return path[keep]


Phase = tuple[float, float, float, float]
"""One constant-acceleration phase of a segment: (duration [s], s0, v0 [1/s], a [1/s^2])."""


def _segment_phases(delta: np.ndarray, vmax: np.ndarray, amax: np.ndarray) -> tuple[float, list[Phase]]:
    """Largest path acceleration and the (duration, s0, v0, a) phases of one rest-to-rest segment."""
    d = np.abs(delta)
    moving = d > _EPS
    vs = float(np.min(vmax[moving] / d[moving]))  # path speed limit [1/s]
    acc = float(np.min(amax[moving] / d[moving]))  # path acceleration limit [1/s^2]
    if vs * vs / acc >= 1.0:  # triangular: never reaches vs
        ta = float(np.sqrt(1.0 / acc))
        return acc, [(ta, 0.0, 0.0, acc), (ta, 0.5, acc * ta, -acc)]
    ta = vs / acc
    da = 0.5 * vs * ta
    tc = (1.0 - 2.0 * da) / vs
    return acc, [(ta, 0.0, 0.0, acc), (tc, da, vs, 0.0), (ta, 1.0 - da, vs, -acc)]


def time_parameterize(
    path: np.ndarray, velocity_limits: np.ndarray, acceleration_limits: np.ndarray, speed_ratio: float
) -> JointTrajectory:
    """Time a (K, 7) piecewise-linear joint path, rest to rest at each waypoint.

    Joint speeds stay within ``speed_ratio * velocity_limits`` [rad/s] and accelerations within
    ``speed_ratio * acceleration_limits`` [rad/s^2] (Baxter's SDK scales both by the same ratio).
    """
    path = np.asarray(path, dtype=float)
    if path.ndim != 2 or path.shape[1] != 7 or len(path) == 0 or not np.all(np.isfinite(path)):
        raise InvalidInputError(f"path must be (K >= 1, 7) finite joint angles; got shape {path.shape}")
    if not (np.isfinite(speed_ratio) and 0.0 < speed_ratio <= 1.0):
        raise InvalidInputError(f"speed_ratio must be in (0, 1]; got {speed_ratio!r}")
    vmax = np.asarray(velocity_limits, dtype=float) * speed_ratio
    amax = np.asarray(acceleration_limits, dtype=float) * speed_ratio
    if vmax.shape != (7,) or amax.shape != (7,) or np.any(vmax <= 0) or np.any(amax <= 0):
        raise InvalidInputError("velocity and acceleration limits must be 7 positive numbers each")
    path = _dedupe(path)
    t = 0.0
    rows: list[tuple[float, int, float, float, float]] = []
    seg_acc = []
    for k in range(len(path) - 1):
        acc, phases = _segment_phases(path[k + 1] - path[k], vmax, amax)
        seg_acc.append(acc)
        for dur, s0, v0, a in phases:
            if dur > 0:
                rows.append((t, k, s0, v0, a))
                t += dur
    cols: list[tuple[float, ...]] = list(zip(*rows, strict=True)) if rows else [(), (), (), (), ()]
    return JointTrajectory(
        waypoints=_ro(path),
        seg_q0=_ro(path[:-1].reshape(-1, 7)),
        seg_delta=_ro(np.diff(path, axis=0).reshape(-1, 7)),
        seg_acc=_ro(seg_acc),
        phase_t0=_ro(cols[0]),
        phase_seg=_ro(cols[1], int),
        phase_s0=_ro(cols[2]),
        phase_v0=_ro(cols[3]),
        phase_a=_ro(cols[4]),
        duration=t,
        velocity_limits=_ro(vmax),
        acceleration_limits=_ro(amax),
    )


def time_arm_path(arm_model: ArmModel, path: np.ndarray, speed_ratio: float) -> JointTrajectory:
    """:func:`time_parameterize` with an ``ArmModel``'s URDF velocity and configured acceleration limits."""
    return time_parameterize(path, arm_model.velocity_limits, arm_model.acceleration_limits, speed_ratio)
