"""The safety monitor (DESIGN sections 5b and 7): speed and separation monitoring, every tick.

While an arm moves, each tick measures its clearance: the distance from the
spheres covering the arm's links (``CollisionChecker.arm_spheres``, so the
value is a lower bound) to the tracked person's capsule body (no safety
margin: the body's own surface) and, for a seated person, to the
wheelchair's boxes. From it the arm's speed follows ISO/TS 15066 speed and
separation monitoring with the constants of ``models/robot/baxter.toml``
``[safety]`` (each with its source there):

    S_p(v_r) = v_h (T_r + T_s) + v_r T_r + v_r T_s / 2 + C + Z_d + Z_r,
    T_s = v_r / a_r (braking evenly at a_r from v_r)

with a_r the arm's braking: its fastest point's speed at full speed over
``stopping_time_s`` (the trajectories brake every joint to rest within it).

- clearance < S_p(0) = v_h T_r + C + Z_d + Z_r: a protective stop (the arm
  brakes to rest on its path and holds; the episode's plan stays), resumed
  when clear;
- otherwise the arm's fastest point moves at most at the v_r where
  S_p(v_r) = clearance: the robot's speed scale, changed by at most
  dt / stopping_time_s per tick (no step in speed beyond the brakes' own).

v_h is the tracked body parts' speed (at least ``still_human_speed_mps``)
while vision reports the person stopped, and 1.6 m/s when it reports them
moving or has lost them. The monitor keeps its figures for the trial's
report: the least clearance, the time spent slowed, the protective stops.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any, cast

import numpy as np
import pinocchio as pin

from app.arms import ARMS
from app.body.capsules import CapsuleBody, capsule_body
from app.body.person import Placement, wheelchair
from app.engine.events import ProtectiveResume, ProtectiveStop, SpeedScaled
from app.engine.ports import SpeedScaledRobot
from app.feasible.placements import estimate_body_size
from app.robot.collision import CollisionChecker
from app.robot.model import ROBOT_CONFIG, BaxterModel
from app.tomlfile import load_settings

if TYPE_CHECKING:
    from app.engine.episode import Episode

SPEED_WINDOW_S = 0.3  # [s] the person's speed: displacement of the body parts over this window
FULL_SPEED = 0.999  # a scale at or above this is full speed


@dataclass(frozen=True)
class SafetySettings:
    """``[safety]`` of ``models/robot/baxter.toml`` (sources there)."""

    human_speed_mps: float = 1.6
    still_human_speed_mps: float = 0.05
    tracker_latency_s: float = 0.15
    stopping_time_s: float = 0.5
    body_uncertainty_m: float = 0.03
    robot_uncertainty_m: float = 0.005

    @staticmethod
    def load(path: Path = ROBOT_CONFIG) -> SafetySettings:
        """``[safety]`` of a robot config file; every value a number in [0, 10)."""

        def in_range(key: str, v: float) -> str | None:
            return None if 0.0 <= v < 10.0 else f"must be a number in [0, 10); got {v!r}"

        return load_settings(SafetySettings, path, "safety", "robot config", in_range)

    def stop_distance(self, v_h: float) -> float:
        """S_p at v_r = 0 [m]: closer than this, the arm must be at rest."""
        return v_h * self.tracker_latency_s + self.body_uncertainty_m + self.robot_uncertainty_m

    def separation(self, v_r: float, v_h: float, a_r: float) -> float:
        """S_p [m] at robot speed v_r [m/s], human speed v_h, braking a_r [m/s^2]."""
        T_s = v_r / a_r
        return v_h * T_s + v_r * self.tracker_latency_s + 0.5 * v_r * T_s + self.stop_distance(v_h)

    def allowed_speed(self, clearance: float, v_h: float, a_r: float) -> float:
        """The robot speed v_r [m/s] at which S_p(v_r) equals ``clearance`` (0 inside S_p(0))."""
        slack = clearance - self.stop_distance(v_h)
        if slack <= 0.0:
            return 0.0
        b = self.tracker_latency_s + v_h / a_r  # S_p - S_p(0) = v^2 / (2 a) + b v
        return a_r * (-b + float(np.sqrt(b * b + 2.0 * slack / a_r)))


class ArmClearance:
    """World spheres covering one arm at a configuration, and their clearance to a body."""

    def __init__(self, baxter: BaxterModel, arm: str, checker: CollisionChecker | None = None):
        self.model = baxter.arm(arm).model
        self.data = self.model.createData()
        spheres = (checker or CollisionChecker(baxter, arm)).arm_spheres
        self.joint = [int(j) + 1 for j in spheres.joint]  # pinocchio's joint index (0 is the universe)
        self.local, self.radii = spheres.local, spheres.radii
        T = baxter.T_world_base
        self.R_base, self.t_base = T.rotation, T.position

    def centres(self, q: np.ndarray) -> np.ndarray:
        """(K, 3) sphere centres [m] in world at q."""
        pin.forwardKinematics(self.model, self.data, np.asarray(q, dtype=float))
        R = np.array([self.data.oMi[j].rotation for j in self.joint])
        t = np.array([self.data.oMi[j].translation for j in self.joint])
        base = np.einsum("kij,kj->ki", R, self.local) + t
        return np.asarray(base @ self.R_base.T + self.t_base)


Boxes = tuple[tuple[tuple[float, float, float], tuple[float, float, float]], ...]
"""Wheelchair boxes as (centre, half extents) [m] in the person frame."""


def _box_distance(points: np.ndarray, boxes: Boxes, placement: Placement) -> np.ndarray:
    """(N,) distance [m] of world points to the nearest of boxes given in the person frame."""
    c, s = np.cos(placement.yaw), np.sin(placement.yaw)
    local = points - np.array([placement.x, placement.y, 0.0])
    local = np.stack([c * local[:, 0] + s * local[:, 1], -s * local[:, 0] + c * local[:, 1], local[:, 2]], 1)
    best = np.full(len(points), np.inf)
    for centre, half in boxes:
        d = np.maximum(np.abs(local - np.array(centre)) - np.array(half), 0.0)
        best = np.minimum(best, np.linalg.norm(d, axis=1))
    return best


class SafetyMonitor:
    """Scales the arms' speed by their clearance to the person (see the module docstring)."""

    def __init__(
        self,
        baxter: BaxterModel,
        settings: SafetySettings | None = None,
        arms: dict[str, ArmClearance] | None = None,
    ):
        self.settings = settings or SafetySettings.load()
        self.arms: dict[str, ArmClearance] = arms or {a: ArmClearance(baxter, a) for a in ARMS}
        self.min_clearance_m = float("inf")
        self.slowed_s = 0.0
        self.protective_stops = 0
        self._stopped = False
        self._arm_stopped: dict[str, bool] = {}  # arm -> inside the protective separation (as recorded)
        self._t: float | None = None
        self._body_key: int | None = None
        self._body: tuple[CapsuleBody, Boxes, Placement] | None = None

    def _obstacles(self, episode: Episode) -> tuple[CapsuleBody, Boxes, Placement]:
        """Capsules of the tracked body and the wheelchair boxes with their placement (cached per frame)."""
        frame, tracked = episode.frame, episode.body
        assert frame is not None and tracked is not None  # tick() measures only with a tracked body
        if id(frame) != self._body_key or self._body is None:
            self._body_key = id(frame)
            body = capsule_body(frame.joints, margin=0.0)
            seated = estimate_body_size(frame).seated
            torso = tracked["torso"].position
            place = Placement(float(torso[0]), float(torso[1]), float(tracked.user_yaw))
            self._body = (body, wheelchair().boxes if seated else (), place)
        return self._body

    def clearance(self, episode: Episode, arm: str, q: np.ndarray) -> float:
        body, boxes, place = self._obstacles(episode)
        c = self.arms[arm].centres(q)
        d = body.distance(c)
        if boxes:
            d = np.minimum(d, _box_distance(c, boxes, place))
        return float(np.min(d - self.arms[arm].radii))

    def human_speed(self, episode: Episode) -> float:
        s = self.settings
        if not (episode.tracker_ok and episode.user_stopped) or not episode._recent_parts:
            return s.human_speed_mps
        t_now, p_now = episode._recent_parts[-1]
        old = [(t, p) for t, p in episode._recent_parts if t <= t_now - SPEED_WINDOW_S]
        if not old:
            return s.human_speed_mps
        t0, p0 = old[-1]
        v = float(np.max(np.linalg.norm(p_now - p0, axis=1))) / max(t_now - t0, 1e-6)
        return max(float(s.still_human_speed_mps), v)

    def tick(self, episode: Episode, t: float) -> None:
        """Measure, then set each moving arm's speed scale (ramped at most dt / T_s per tick)."""
        robot, s = cast(SpeedScaledRobot, episode.robot), self.settings  # the monitor needs the scale
        dt = 0.0 if self._t is None else max(0.0, t - self._t)
        self._t = t
        moving = [a for a in ARMS if robot.is_moving(t, a)]
        for a in ARMS:
            if a not in moving:
                self._arm_stopped.pop(a, None)  # the motion ended (reached or halted): its stop with it
        if not moving or episode.frame is None or episode.body is None:
            self._stopped = False
            return
        v_h = self.human_speed(episode)
        stop_d = s.stop_distance(v_h)
        stopped_now = False
        for arm in moving:
            q = robot.q(arm, t)
            d = self.clearance(episode, arm, q)
            self.min_clearance_m = min(self.min_clearance_m, d)
            scale = robot.speed_scale(arm)
            qd = robot.qd(arm, t) / max(scale, 1e-9)  # the trajectory's own rate (scale 1)
            eps = 1e-3
            pts = self.arms[arm].centres(q)
            nominal = float(np.max(np.linalg.norm(self.arms[arm].centres(q + eps * qd) - pts, axis=1))) / eps
            if d < stop_d:
                target = 0.0
                stopped_now = True
            else:
                a_r = max(nominal, 1e-3) / s.stopping_time_s
                v = s.allowed_speed(d, v_h, a_r)
                target = 1.0 if nominal <= 1e-6 else min(1.0, v / nominal)
            step = dt / s.stopping_time_s if s.stopping_time_s > 0 else 1.0
            new = float(np.clip(target, scale - step, scale + step)) if dt > 0 else target
            new = max(0.0, min(1.0, new))
            robot.set_speed_scale(arm, new, t)
            self._record(episode, arm, scale, new, d, stop_d, d < stop_d, t)
            if new < FULL_SPEED:
                self.slowed_s += dt
        if stopped_now and not self._stopped:
            self.protective_stops += 1
        self._stopped = stopped_now

    def _record(
        self,
        episode: Episode,
        arm: str,
        old: float,
        new: float,
        clearance: float,
        stop_d: float,
        stopped: bool,
        t: float,
    ) -> None:
        """Every change of the scale, and each protective stop and resume, as events of the record
        (so that replay and export move the arm as it moved)."""
        rel, line = episode._rel(), episode._line()
        if stopped != self._arm_stopped.get(arm, False):
            self._arm_stopped[arm] = stopped
            if stopped:
                episode.emit(
                    ProtectiveStop(rel, line, arm=arm, clearance_m=clearance, stop_distance_m=stop_d)
                )
            else:
                episode.emit(ProtectiveResume(rel, line, arm=arm, clearance_m=clearance))
        if new != old:
            clock = getattr(episode.robot, "trajectory_clock", None)
            tau = clock(arm, t) if clock is not None else None
            episode.emit(SpeedScaled(rel, line, arm=arm, scale=new, tau=tau, clearance_m=clearance))

    def figures(self) -> dict[str, Any]:
        return {
            "min_clearance_m": None
            if not np.isfinite(self.min_clearance_m)
            else round(self.min_clearance_m, 4),
            "slowed_s": round(self.slowed_s, 3),
            "protective_stops": self.protective_stops,
        }
