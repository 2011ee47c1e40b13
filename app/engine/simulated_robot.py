"""A simulated Baxter that executes timed joint trajectories on a clock.

It stands in for the robot when no hardware is attached (the default of
``make run`` and every batch experiment): each arm follows its current
:class:`~app.planning.trajectory.JointTrajectory` from the time it was
started, halts smoothly on the path when told, and otherwise rests.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from app.planning.trajectory import JointTrajectory
from app.robot.model import ARMS, BaxterModel, check_arm


@dataclass
class _ArmMotion:
    q_rest: np.ndarray
    trajectory: JointTrajectory | None = None
    t0: float = 0.0
    halted: bool = False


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
        return m.trajectory.sample(t - m.t0)[0]

    def qd(self, arm: str, t: float) -> np.ndarray:
        m = self._arms[check_arm(arm)]
        if m.trajectory is None:
            return np.zeros(7)
        return m.trajectory.sample(t - m.t0)[1]

    def execute(self, arm: str, trajectory: JointTrajectory, t: float) -> None:
        """Start following ``trajectory`` at time t; it must start where the arm is."""
        m = self._arms[check_arm(arm)]
        here = self.q(arm, t)
        assert np.allclose(trajectory.start_q, here, atol=1e-6), "trajectory must start at the arm's state"
        m.q_rest, m.trajectory, m.t0, m.halted = here, trajectory, t, False

    def halt(self, arm: str, t: float) -> float:
        """Stop smoothly on the path; returns the time [s] at which the arm is at rest."""
        m = self._arms[check_arm(arm)]
        if m.trajectory is None:
            return t
        m.trajectory = m.trajectory.halt(t - m.t0)
        m.halted = True
        return m.t0 + m.trajectory.duration

    def halt_all(self, t: float) -> float:
        return max(self.halt(a, t) for a in ARMS)

    def is_moving(self, t: float, arm: str | None = None) -> bool:
        arms = ARMS if arm is None else (check_arm(arm),)
        for a in arms:
            m = self._arms[a]
            if m.trajectory is not None and t - m.t0 < m.trajectory.duration:
                return True
        return False

    def is_halting(self, t: float) -> bool:
        """True while every moving arm is decelerating to a halt (no motion is being pursued)."""
        return all(self._arms[a].halted for a in ARMS if self.is_moving(t, a))

    def settle(self, t: float) -> None:
        """Forget finished trajectories (the arm rests at their end)."""
        for a in ARMS:
            m = self._arms[a]
            if m.trajectory is not None and t - m.t0 >= m.trajectory.duration:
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
