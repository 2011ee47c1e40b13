"""A simulated Baxter that executes timed joint trajectories on a clock.

It stands in for the robot when no hardware is attached (the default of
``make run`` and every batch experiment): each arm follows its current
:class:`~app.planning.trajectory.JointTrajectory` from the time it was
started, halts smoothly on the path when told, and otherwise rests.

A speed scale in [0, 1] (:meth:`SimulatedBaxter.set_speed_scale`, the safety
monitor's, like a real controller's speed override) plays the trajectory
slower: its own clock advances ``scale`` seconds per second; 0 holds the arm
on its path (a protective stop) until the scale rises again.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from app.arms import ARMS, check_arm
from app.planning.trajectory import JointTrajectory
from app.robot.model import BaxterModel

STOPPED_SCALE = 0.02  # a halt at a speed scale below this is at rest at once (a few mm/s at most)


@dataclass
class _ArmMotion:
    q_rest: np.ndarray
    trajectory: JointTrajectory | None = None
    t0: float = 0.0  # episode time at which the trajectory clock read tau0
    halted: bool = False
    tau0: float = 0.0
    scale: float = 1.0

    def tau(self, t: float) -> float:
        """The trajectory's own clock [s] at episode time t."""
        return self.tau0 + self.scale * (t - self.t0)


class SimulatedBaxter:
    """Both arms of Baxter, moved by trajectories in time [s] of the episode clock."""

    def __init__(self, baxter: BaxterModel, q0: dict[str, np.ndarray] | None = None):
        self.baxter = baxter
        start = q0 or {a: baxter.arm(a).home for a in ARMS}
        self._arms = {a: _ArmMotion(np.array(start[a], dtype=float)) for a in ARMS}
        self._grippers: tuple[np.ndarray, np.ndarray] | None = None

    def q(self, arm: str, t: float) -> np.ndarray:
        """(7,) joint positions [rad] of an arm at time t."""
        m = self._arms[check_arm(arm)]
        if m.trajectory is None:
            return m.q_rest.copy()
        return m.trajectory.sample(m.tau(t))[0]

    def qd(self, arm: str, t: float) -> np.ndarray:
        """(7,) joint velocities [rad/s] at time t, the speed scale applied."""
        m = self._arms[check_arm(arm)]
        if m.trajectory is None:
            return np.zeros(7)
        return m.trajectory.sample(m.tau(t))[1] * m.scale

    def trajectory_clock(self, arm: str, t: float) -> float | None:
        """The arm's trajectory's own clock [s] at time t (None when it follows none)."""
        m = self._arms[check_arm(arm)]
        return None if m.trajectory is None else m.tau(t)

    def speed_scale(self, arm: str) -> float:
        return self._arms[check_arm(arm)].scale

    def set_speed_scale(self, arm: str, scale: float, t: float) -> None:
        """From time t on, play the arm's trajectory at ``scale`` (0 holds it on its path)."""
        m = self._arms[check_arm(arm)]
        scale = float(min(1.0, max(0.0, scale)))
        if m.trajectory is not None:
            m.tau0, m.t0 = m.tau(t), t
        m.scale = scale

    def execute(self, arm: str, trajectory: JointTrajectory, t: float) -> None:
        """Start following ``trajectory`` at time t; it must start where the arm is."""
        m = self._arms[check_arm(arm)]
        here = self.q(arm, t)
        assert np.allclose(trajectory.start_q, here, atol=1e-6), "trajectory must start at the arm's state"
        m.q_rest, m.trajectory, m.t0, m.halted, m.tau0 = here, trajectory, t, False, 0.0

    def halt(self, arm: str, t: float) -> float:
        """Stop smoothly on the path; returns the time [s] at which the arm is at rest."""
        m = self._arms[check_arm(arm)]
        if m.trajectory is None:
            return t
        if m.scale < STOPPED_SCALE:  # held by a protective stop: at rest where it is
            m.q_rest, m.trajectory, m.halted = self.q(arm, t), None, True
            return t
        tau = m.tau(t)
        m.trajectory = m.trajectory.halt(tau)
        m.tau0, m.t0, m.halted = tau, t, True
        return t + (m.trajectory.duration - tau) / m.scale

    def halt_all(self, t: float) -> float:
        return max(self.halt(a, t) for a in ARMS)

    def is_moving(self, t: float, arm: str | None = None) -> bool:
        arms = ARMS if arm is None else (check_arm(arm),)
        for a in arms:
            m = self._arms[a]
            if m.trajectory is not None and m.tau(t) < m.trajectory.duration:
                return True
        return False

    def is_halting(self, t: float) -> bool:
        """True while every moving arm is decelerating to a halt (no motion is being pursued)."""
        return all(self._arms[a].halted for a in ARMS if self.is_moving(t, a))

    def settle(self, t: float) -> None:
        """Forget finished trajectories (the arm rests at their end)."""
        for a in ARMS:
            m = self._arms[a]
            if m.trajectory is not None and m.tau(t) >= m.trajectory.duration:
                m.q_rest, m.trajectory = m.trajectory.end_q.copy(), None

    def gripper_positions(self, t: float) -> np.ndarray:
        """(2, 3) world positions of both grippers [m] (for occlusion of the camera)."""
        qs = np.concatenate([self.q(a, t) for a in ARMS])
        if self._grippers is None or not np.array_equal(qs, self._grippers[0]):  # FK only when moved
            pts = np.array(
                [
                    self.baxter.arm(a).gripper_se3(q).translation
                    for a, q in zip(ARMS, qs.reshape(2, 7), strict=True)
                ]
            )
            self._grippers = (qs, pts)
        return self._grippers[1].copy()
