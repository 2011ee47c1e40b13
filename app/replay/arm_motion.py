"""Baxter's joint motion over a stored episode, rebuilt from its events.

Execution events carry the timed trajectory the arm followed
(``app.engine.payloads``); ``execution_halted`` stops it on the path at the
segment's deceleration limit, as the robot did; ``speed_scaled`` (the safety
monitor's speed scale, ISO/TS 15066) plays the rest of the motion slower, or
holds it, from its time on, as the robot played it. The arms start at the
``episode_started`` event's ``q0``. Episodes stored before events carried
trajectories have only the planned path: timing it again with the robot's
limits and speed ratio (``time_arm_path``, as the planner did) gives the same
motion; a resumed motion (A2.9) of such an episode is drawn as a straight
joint-space move from where the arm rested to where the goal was reached, at
the time it was reached, and the arms start at home.
"""

from __future__ import annotations

import bisect
from collections.abc import Iterable
from dataclasses import dataclass, replace
from typing import Any

import numpy as np

from app.arms import ARMS
from app.engine.payloads import trajectory_from_payload
from app.engine.simulated_robot import STOPPED_SCALE
from app.planning.trajectory import JointTrajectory, time_arm_path
from app.robot.model import BaxterModel


@dataclass(frozen=True)
class _Segment:
    t0: float
    """[s] episode time the segment starts."""
    trajectory: JointTrajectory | None
    """Timed path whose own clock reads ``tau0`` at t0; None for a straight move q_from -> q_to
    over [t0, t1]."""
    q_from: np.ndarray
    q_to: np.ndarray
    t1: float
    """[s] when the arm comes to rest at the segment's end (inf while a protective stop holds it)."""
    tau0: float = 0.0
    scale: float = 1.0
    """The safety monitor's speed scale: the trajectory's clock advances ``scale`` s per s."""

    def tau(self, t: float) -> float:
        return self.tau0 + self.scale * (t - self.t0)

    def q(self, t: float) -> np.ndarray:
        if self.trajectory is not None:
            q: np.ndarray = self.trajectory.sample(self.tau(t))[0]
            return q
        if t >= self.t1 or self.t1 <= self.t0:
            return self.q_to.copy()
        s = (t - self.t0) / (self.t1 - self.t0)
        q_t: np.ndarray = self.q_from + s * (self.q_to - self.q_from)
        return q_t

    def halted(self, t: float) -> list[_Segment]:
        """This motion stopped at t as the robot stops it (a straight move stops where it is)."""
        if self.trajectory is not None:
            if self.scale < STOPPED_SCALE:  # held by a protective stop: at rest where it is from t
                q = self.q(t)
                return [replace(self, t1=t), _Segment(t, None, q, q, t)]
            tau = self.tau(t)
            traj = self.trajectory.halt(tau)
            rest = max(traj.duration - tau, 0.0) / max(self.scale, STOPPED_SCALE)
            return [replace(self, trajectory=traj, q_to=traj.end_q.copy(), t1=t + rest)]
        q = self.q(t)
        return [_Segment(self.t0, None, self.q_from, q, min(t, self.t1))]

    def scaled(self, t: float, scale: float, tau: float | None) -> _Segment:
        """The rest of this motion from t on at a new speed scale (``tau``: the recorded clock at t)."""
        if self.trajectory is None:
            return _Segment(t, None, self.q(t), self.q_to, max(t, self.t1))
        return _timed(t, self.trajectory, self.tau(t) if tau is None else float(tau), scale, self.q_from)


def _timed(
    t0: float, traj: JointTrajectory, tau0: float, scale: float, q_from: np.ndarray | None = None
) -> _Segment:
    rest = max(traj.duration - tau0, 0.0)
    t1 = t0 + rest / scale if scale > 0 else (t0 if rest == 0 else np.inf)
    start = traj.start_q if q_from is None else q_from
    return _Segment(t0, traj, start, traj.end_q, t1, tau0, scale)


class ArmMotion:
    """Both arms' joint positions at any episode time [s] of one stored episode."""

    def __init__(self, baxter: BaxterModel, events: Iterable[tuple[float, str, dict[str, Any]]]) -> None:
        self.baxter = baxter
        self.home: dict[str, np.ndarray] = {a: np.array(baxter.arm(a).home, dtype=float) for a in ARMS}
        self._segs: dict[str, list[_Segment]] = {a: [] for a in ARMS}
        evs = list(events)
        self.end_t = max((t for t, _, _ in evs), default=0.0)
        """[s] the last event's time (a motion still held by a protective stop is drawn up to it)."""
        scale: dict[str, float] = dict.fromkeys(
            ARMS, 1.0
        )  # the robot keeps its speed scale from one motion to the next
        goal_arm: dict[str, str] = {}
        for i, (t, kind, p) in enumerate(evs):
            if kind == "episode_started" and p.get("q0"):
                self.home = {a: np.asarray(p["q0"][a], dtype=float) for a in ARMS if a in p["q0"]} | {
                    a: self.home[a] for a in ARMS if a not in p["q0"]
                }
            elif kind in ("execution_started", "execution_resumed") and p.get("trajectory"):
                arm = p.get("arm") or goal_arm.get(p.get("goal", ""), "right")
                goal_arm[p.get("goal", "")] = arm
                traj = trajectory_from_payload(p["trajectory"])
                self._add(arm, _timed(t, traj, 0.0, scale[arm]))
            elif kind == "speed_scaled" and p.get("arm") in ARMS:
                arm = p["arm"]
                scale[arm] = float(p.get("scale", 1.0))
                segs = self._segs[arm]
                if segs and segs[-1].trajectory is not None and segs[-1].t1 > t:
                    segs[-1] = replace(segs[-1], t1=t)
                    segs.append(segs[-1].scaled(t, scale[arm], p.get("tau")))
            elif kind == "execution_started":
                arm = p.get("arm") or "right"
                goal_arm[p.get("goal", "")] = arm
                path = np.asarray(p.get("waypoints") or [], dtype=float)
                if path.ndim == 2 and path.shape[1] == 7 and len(path):
                    traj = time_arm_path(baxter.arm(arm), path, baxter.config.speed_ratio)
                    self._add(arm, _timed(t, traj, 0.0, scale[arm]))
            elif kind == "execution_halted":
                arm = goal_arm.get(p.get("goal", ""), "right")
                segs = self._segs[arm]
                if segs and segs[-1].t1 > t:
                    segs[-1:] = segs[-1].halted(t)
            elif kind == "execution_resumed":
                arm = goal_arm.get(p.get("goal", ""), "right")
                end = next(
                    (
                        (tr, pr)
                        for tr, kr, pr in evs[i + 1 :]
                        if kr == "goal_reached" and pr.get("goal") == p.get("goal")
                    ),
                    None,
                )
                if end is not None and len(end[1].get("q") or []) == 7:
                    q0 = self.q(arm, t)
                    self._add(arm, _Segment(t, None, q0, np.asarray(end[1]["q"], dtype=float), end[0]))

    def _add(self, arm: str, seg: _Segment) -> None:
        segs = self._segs[arm]
        if segs and segs[-1].t1 > seg.t0:
            segs[-1:] = segs[-1].halted(seg.t0)
        segs.append(seg)

    def q(self, arm: str, t: float) -> np.ndarray:
        """(7,) joint positions [rad] of ``arm`` at episode time t."""
        segs = self._segs[arm]
        i = bisect.bisect_right([s.t0 for s in segs], t) - 1
        return self.home[arm].copy() if i < 0 else segs[i].q(t)

    def moving(self, t: float) -> bool:
        return any(s.t0 <= t < s.t1 for a in ARMS for s in self._segs[a])

    def motion_spans(self) -> list[tuple[float, float]]:
        """[t0, t1] of every motion of either arm, in start order."""
        return sorted((s.t0, min(s.t1, max(self.end_t, s.t0))) for a in ARMS for s in self._segs[a])

    def sample_times(self, rate_hz: float = 30.0) -> np.ndarray:
        """Times worth drawing: 0, and every 1/rate during each motion and its end."""
        ts = [np.array([0.0])]
        for t0, t1 in self.motion_spans():
            ts.append(np.append(np.arange(t0, t1, 1.0 / rate_hz), t1))
        return np.unique(np.concatenate(ts))
