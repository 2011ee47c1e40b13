"""Baxter's kinematic model in the world frame (pinocchio adapter).

The full model has 19 joints; each arm is a 7-DoF reduced model (the other
joints locked at their neutral values) so that IK and planning work in the
arm's own joint space. ``T_world_base`` places the URDF's base frame at the
top of the pedestal (DESIGN section 2).
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cache
from pathlib import Path

import numpy as np
import pinocchio as pin

from app.arms import ARM_JOINT_SUFFIXES, ARMS, ArmName, check_arm, gripper_frame  # noqa: F401 (re-exported)
from app.errors import ConfigError, UnknownNameError
from app.geometry import Pose
from app.paths import MODELS_DIR
from app.robot.assets import baxter_assets
from app.tomlfile import read_toml

ROBOT_CONFIG = MODELS_DIR / "robot" / "baxter.toml"


@dataclass(frozen=True)
class RobotConfig:
    """What the URDF does not say: placement, speed ratio, accelerations, home."""

    T_world_base: Pose
    speed_ratio: float
    acceleration_limits: np.ndarray  # (7,) [rad/s^2], s0..w2
    home: dict[str, np.ndarray]  # arm -> (7,) [rad]

    @staticmethod
    def load(path: Path = ROBOT_CONFIG) -> RobotConfig:
        f = str(path)
        raw = read_toml(path, "robot config")
        try:
            T = raw["T_world_base"]
            pose = Pose(np.array(T["position"], float), np.array(T["quat"], float))
            ratio = float(raw["speed_ratio"])
            acc = np.array([float(raw["acceleration_limits"][s]) for s in ARM_JOINT_SUFFIXES])
            home: dict[str, np.ndarray] = {a: np.array(raw["home"][a], dtype=float) for a in ARMS}
        except KeyError as e:
            raise ConfigError(f, str(e.args[0]), "missing") from None
        if not 0.0 < ratio <= 1.0:
            raise ConfigError(f, "speed_ratio", f"{ratio} is out of range", "0 < speed_ratio <= 1")
        if np.any(acc <= 0):
            raise ConfigError(f, "acceleration_limits", "must be positive")
        for a, q in home.items():
            if q.shape != (7,):
                raise ConfigError(f, f"home.{a}", "needs 7 joint values", "s0 s1 e0 e1 w0 w1 w2")
        return RobotConfig(pose, ratio, acc, home)


class ArmModel:
    """One 7-DoF arm: reduced pinocchio model, limits and gripper FK in world."""

    def __init__(self, arm: ArmName, full: pin.Model, config: RobotConfig):
        self.arm = arm
        self.joint_names = tuple(f"{arm}_{s}" for s in ARM_JOINT_SUFFIXES)
        keep = {full.getJointId(n) for n in self.joint_names}
        lock = [j for j in range(1, full.njoints) if j not in keep]
        self.model: pin.Model = pin.buildReducedModel(full, lock, pin.neutral(full))
        self.data: pin.Data = self.model.createData()
        assert self.model.nq == 7
        self.lower = np.array(self.model.lowerPositionLimit)  # [rad]
        self.upper = np.array(self.model.upperPositionLimit)  # [rad]
        self.velocity_limits = np.array(self.model.velocityLimit)  # [rad/s], URDF
        self.acceleration_limits = config.acceleration_limits.copy()  # [rad/s^2]
        self.home = config.home[arm].copy()
        self.T_world_base = config.T_world_base
        self._oMbase = pin.SE3(config.T_world_base.rotation, config.T_world_base.position)
        self.gripper_frame_id = self.model.getFrameId(gripper_frame(arm))

    def gripper_pose(self, q: np.ndarray) -> Pose:
        """``T_world_gripper`` at joint configuration q (7,)."""
        M = self.gripper_se3(q)
        return Pose.from_rotation(M.rotation, M.translation)

    def gripper_se3(self, q: np.ndarray) -> pin.SE3:
        pin.framesForwardKinematics(self.model, self.data, np.asarray(q, dtype=float))
        return self._oMbase * self.data.oMf[self.gripper_frame_id]

    def frame_pose(self, q: np.ndarray, frame: str) -> Pose:
        """``T_world_frame`` of any frame of the arm's model."""
        if not self.model.existFrame(frame):
            names = sorted({f.name for f in self.model.frames})
            raise UnknownNameError("frame", frame, names)
        pin.framesForwardKinematics(self.model, self.data, np.asarray(q, dtype=float))
        M = self._oMbase * self.data.oMf[self.model.getFrameId(frame)]
        return Pose.from_rotation(M.rotation, M.translation)

    def within_limits(self, q: np.ndarray, tol: float = 1e-9) -> bool:
        q = np.asarray(q)
        return bool(np.all(q >= self.lower - tol) and np.all(q <= self.upper + tol))


class BaxterModel:
    """The whole robot: full pinocchio models plus one :class:`ArmModel` per arm."""

    def __init__(self, config: RobotConfig | None = None):
        assets = baxter_assets()
        self.assets = assets
        self.config = config or RobotConfig.load()
        # The collision geometry only: the visual meshes (the viewer loads its own) took ~1.6 s of CPU
        # in every process that loads Baxter (the app, its planner worker, each simulate worker).
        self.model, self.collision_model = pin.buildModelsFromUrdf(
            str(assets.urdf), package_dirs=[str(assets.share)], geometry_types=[pin.GeometryType.COLLISION]
        )
        self.arms: dict[str, ArmModel] = {a: ArmModel(a, self.model, self.config) for a in ARMS}
        self.T_world_base = self.config.T_world_base

    def arm(self, name: str) -> ArmModel:
        return self.arms[check_arm(name)]

    def full_configuration(self, arm_q: dict[str, np.ndarray]) -> np.ndarray:
        """(19,) configuration of the full model from per-arm (7,) values; rest neutral."""
        q: np.ndarray = pin.neutral(self.model)
        for a, qa in arm_q.items():
            for name, v in zip(self.arm(a).joint_names, qa, strict=True):
                q[self.model.joints[self.model.getJointId(name)].idx_q] = v
        return q


@cache
def default_baxter() -> BaxterModel:
    """The robot of ``models/robot/baxter.toml``, loaded once per process."""
    return BaxterModel()
