"""The gripper's path along a planned trajectory (forward kinematics; no viser)."""

from __future__ import annotations

import numpy as np

from app.planning.trajectory import JointTrajectory
from app.robot.model import BaxterModel

PATH_SAMPLES = 60  # gripper positions drawn along a planned trajectory


def gripper_path(baxter: BaxterModel, arm: str, trajectory: JointTrajectory) -> np.ndarray:
    """(N, 3) world gripper positions [m] along the trajectory."""
    qs, _ = trajectory.sample_many(np.linspace(0.0, trajectory.duration, PATH_SAMPLES))
    model = baxter.arm(arm)
    return np.array([model.gripper_pose(q).position for q in qs])
