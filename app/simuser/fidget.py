"""Fidgeting while the robot moves: the reason turn-taking exists.

Fidgets arrive as a Poisson process at ``fidget_rate_per_min`` while the
robot's arms move (none otherwise). Each one is, at random, a raise of the
left or the right arm part by ``fidget_amplitude_m`` or a shift of the whole
body by that much in a random horizontal direction; a pause of 0.5-1.5 s;
then back. Larger than a stop epsilon of 5-10 cm, it flips the vision
module's "stopped" to "moving". Fidgets are offsets on a second
:class:`~app.simuser.motion.Timeline` added to the posture the person holds,
so they never shift where a request leaves the person; they respect the
hidden limits and the robot's base like any other move.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np

from app.simuser import calibration as cal
from app.simuser.motion import STATE_SIZE, Timeline, X, Y
from app.simuser.profile import UserProfile
from app.simuser.reach import BodyKinematics, arm_state_for_height, furthest_allowed

_LOOKAHEAD_S = 4.0  # [s] a fidget needs the held posture to stay still this long
_KINDS = ("left_arm", "right_arm", "shift")
_PATH_SAMPLES = 9  # poses along a fidget checked against the robot (every ~1.5 cm of a 12 cm one)
_BACK_RETRY_S = 0.5  # [s] a return that would go into the robot's arm is tried again this much later

ArmSpheres = Callable[[], tuple[np.ndarray, np.ndarray]]
"""The robot's arms as they are now: sphere centres (K, 3) [m] in world and radii (K,) [m]."""


class Fidgets:
    """The fidget offsets of one person, drawn from the behaviour random stream."""

    def __init__(self, rng: np.random.Generator, kin: BodyKinematics, profile: UserProfile) -> None:
        self.rng, self.kin, self.profile = rng, kin, profile
        self.timeline = Timeline(np.zeros(STATE_SIZE))
        self.robot_moving = False
        self.next_t: float | None = None
        self.changed_from = math.inf
        self.count = 0
        """Fidgets made so far."""
        self.grippers: np.ndarray | None = None
        """(N, 3) the robot's gripper positions [m] as last seen: a person does not fidget into them."""
        self.arm_body: ArmSpheres | None = None
        """The robot's whole arms (every link) as the person sees them now, if it can: a person does
        not fidget into a shoulder or an elbow either, nor move back into an arm that came near."""
        self._back: tuple[float, float] | None = None
        """(start [s], duration [s]) of the return of the fidget under way, not yet begun."""

    def _gap(self) -> float:
        return float(self.rng.exponential(60.0 / self.profile.fidget_rate_per_min))

    def set_robot_moving(self, t: float, moving: bool) -> bool:
        """Returns True when the future schedule changed."""
        if moving == self.robot_moving:
            return False
        self.robot_moving = moving
        if moving and self.profile.fidget_rate_per_min > 0 and self.profile.fidget_amplitude_m > 0:
            self.next_t = t + self._gap()
        else:
            self.next_t = None
        return False  # fidgets are realised lazily in realise(): nothing scheduled changed yet

    def realise(self, t: float, base: Timeline) -> bool:
        """Start every fidget due up to t; True if any started (then see ``changed_from``)."""
        started = False
        self.changed_from = math.inf
        while self.next_t is not None and self.next_t <= t:
            tf = self.next_t
            self.next_t = tf + self._gap()
            if tf < self.timeline.busy_until() or not base.static_between(tf, tf + _LOOKAHEAD_S):
                continue  # busy fidgeting, or moving on request: no fidget now
            if self._start(tf, base.at(tf)):
                started = True
                self.changed_from = min(self.changed_from, tf)
        return started

    def _start(self, tf: float, held: np.ndarray) -> bool:
        p = self.profile
        amp = p.fidget_amplitude_m
        kind = _KINDS[int(self.rng.integers(len(_KINDS)))]
        if kind == "shift":
            phi = float(self.rng.uniform(0.0, 2.0 * np.pi))
            target = held.copy()
            target[[X, Y]] += amp * np.array([np.cos(phi), np.sin(phi)])
            speed = p.walking_mps
        else:
            target = arm_state_for_height(self.kin, held, kind.removesuffix("_arm"), amp)
            speed = p.arm_mps
        stop = furthest_allowed(self.kin, held, self.kin.clamp(target), p.limits)
        offset = stop.fraction * (self.kin.clamp(target) - held)
        if not np.any(np.abs(offset) > 1e-6) or self._towards_robot(held, offset):
            return False
        out = max(0.6, amp / speed)  # [s] quick and small: faster than a requested move
        hold = float(self.rng.uniform(*cal.FIDGET_HOLD_S))
        self.timeline.add(tf, out, offset)
        self.timeline.add(tf + out + hold, out, np.zeros(STATE_SIZE))
        self._back = (tf + out + hold, out)
        self.count += 1
        return True

    def hold_back(self, t_last: float, t: float, base: np.ndarray) -> float:
        """Before a fidget's return begins in (t_last, t]: stay out while it would go into the robot.

        The way back was clear when the fidget began; the arm may have come into it since (the
        engine re-plans once the person holds still). Then the person waits where they are and
        tries again ``_BACK_RETRY_S`` later. ``base``: the posture the fidget is added to. Returns
        the time from which the person's motion changed (inf: unchanged).
        """
        if self._back is None:
            return math.inf
        t_back, out = self._back
        if t_back <= t_last:  # under way already
            self._back = None
            return math.inf
        if t_back > t:
            return math.inf
        offset = self.timeline.at(t_back)
        if not self._towards_robot(base + offset, -offset):
            self._back = None
            return math.inf
        self.timeline.add(t_back, 1e-6, offset)  # hold: drops the return
        self.timeline.add(t_back + _BACK_RETRY_S, out, np.zeros(STATE_SIZE))
        self._back = (t_back + _BACK_RETRY_S, out)
        return t_back

    def _obstacles(self) -> tuple[np.ndarray, np.ndarray] | None:
        """Centres (K, 3) and radii (K,) of what the person keeps away from: grippers and arms."""
        parts = []
        if self.grippers is not None and len(self.grippers):
            parts.append((self.grippers, np.zeros(len(self.grippers))))
        if self.arm_body is not None:
            parts.append(self.arm_body())
        if not parts:
            return None
        return np.vstack([c for c, _ in parts]), np.concatenate([r for _, r in parts])

    def _towards_robot(self, held: np.ndarray, offset: np.ndarray) -> bool:
        """A person who sees the robot's arm does not move a body part into its reach.

        True when the move from ``held`` by ``offset`` would bring any joint closer to the
        robot (a gripper, or the surface of any sphere covering an arm's links) than
        ``FIDGET_KEEP_AWAY_M`` and closer than it already is, anywhere on its way (an arm
        raised by shoulder flexion swings the hand forwards and up: its end can lie further
        from a gripper than its start while its path goes through it, which put a hand
        through a held gripper; a shift or a lean brought the shoulder against a halted arm's
        upper shoulder link, which no gripper was near).
        """
        obstacles = self._obstacles()
        if obstacles is None:
            return False
        centres, radii = obstacles
        path = held + np.linspace(0.0, 1.0, _PATH_SAMPLES)[:, None] * offset
        joints = self.kin.joints(path)  # (samples, 15, 3) along the move's straight way in state
        gap = np.linalg.norm(joints[:, :, None] - centres[None, None], axis=-1) - radii
        d = gap.min(axis=(1, 2))
        return bool((d[1:] < cal.FIDGET_KEEP_AWAY_M).any() and d[1:].min() < d[0])

    def values(self, ts: np.ndarray) -> np.ndarray:
        return self.timeline.values(ts)

    def moving(self, t: float) -> bool:
        return self.timeline.moving(t)

    def prune(self, t: float) -> None:
        self.timeline.prune(t)
