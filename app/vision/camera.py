"""The skeleton tracker's camera: where it is (``T_world_camera``) and how it projects.

Camera space is the Kinect's own (Kinect v1 and v2 SDKs): x to the sensor's
left as seen from the sensor, y up, z away from the sensor (the optical
axis), metres. Pixels: column u grows to the right of the image as the
sensor sees the scene, row v grows downwards::

    u = cx - fx * x / z        v = cy - fy * y / z

The default camera (``models/camera/kinect_head.toml``) is a Kinect v1 on
Baxter's head looking at the user, 18 degrees down.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import cached_property
from pathlib import Path

import numpy as np

from app.errors import ConfigError, InvalidInputError
from app.geometry import Pose, matrix_to_quat
from app.paths import MODELS_DIR
from app.skeleton import SkeletonFrame
from app.tomlfile import check_keys, read_toml
from app.vision.frames import checked_frame

DEFAULT_CAMERA = MODELS_DIR / "camera" / "kinect_head.toml"


@dataclass(frozen=True)
class CameraModel:
    """A pinhole depth camera placed in world."""

    T_world_camera: Pose
    """Maps camera-space points to world."""
    width: int = 640
    """Image width [px]."""
    height: int = 480
    """Image height [px]."""
    fx: float = 575.8157
    """Focal length [px] along u (Kinect v1 depth, ROS openni_camera default)."""
    fy: float = 575.8157
    """Focal length [px] along v."""
    cx: float = 319.5
    """Principal point column [px]."""
    cy: float = 239.5
    """Principal point row [px]."""
    min_depth_m: float = 0.8
    """Nearest depth [m] the sensor measures."""
    max_depth_m: float = 4.0
    """Farthest depth [m] the sensor measures."""
    name: str = field(default="camera", compare=False)

    def __post_init__(self) -> None:
        w, h = self.width, self.height
        if not (isinstance(w, int) and isinstance(h, int) and w > 0 < h):
            raise InvalidInputError(f"camera image size must be positive integers; got {w}x{h}")
        for k in ("fx", "fy", "cx", "cy", "min_depth_m", "max_depth_m"):
            if not np.isfinite(getattr(self, k)):
                raise InvalidInputError(f"camera {k} must be finite")
        if self.fx <= 0 or self.fy <= 0 or not (0 < self.min_depth_m < self.max_depth_m):
            raise InvalidInputError("camera needs fx, fy > 0 and 0 < min_depth_m < max_depth_m")

    @cached_property
    def _R(self) -> np.ndarray:
        return self.T_world_camera.rotation

    @cached_property
    def _p(self) -> np.ndarray:
        return self.T_world_camera.position

    def to_world_points(self, pts: np.ndarray) -> np.ndarray:
        """(N, 3) camera-space points -> world."""
        return np.asarray(np.asarray(pts, dtype=float) @ self._R.T + self._p)

    def to_camera_points(self, pts: np.ndarray) -> np.ndarray:
        """(N, 3) world points -> camera space."""
        return np.asarray((np.asarray(pts, dtype=float) - self._p) @ self._R)

    def to_world(self, frame: SkeletonFrame) -> SkeletonFrame:
        """A camera-frame skeleton in world (a world one is returned as is)."""
        if frame.frame == "world":
            return frame
        return checked_frame(frame.t, self.to_world_points(frame.joints), "world", frame.confidence)

    def to_camera(self, frame: SkeletonFrame) -> SkeletonFrame:
        """A world-frame skeleton in camera space (a camera one is returned as is)."""
        if frame.frame == "camera":
            return frame
        return checked_frame(frame.t, self.to_camera_points(frame.joints), "camera", frame.confidence)

    def project(self, points: np.ndarray, frame: str = "camera") -> np.ndarray:
        """(N, 2) pixel coordinates (u, v) of (N, 3) points; NaN for points behind the camera."""
        p = np.asarray(points, dtype=float).reshape(-1, 3)
        if frame == "world":
            p = self.to_camera_points(p)
        elif frame != "camera":
            raise InvalidInputError(f"project: frame must be 'camera' or 'world'; got {frame!r}")
        z = np.where(p[:, 2] > 1e-9, p[:, 2], np.nan)
        return np.column_stack([self.cx - self.fx * p[:, 0] / z, self.cy - self.fy * p[:, 1] / z])

    @cached_property
    def pixel_directions(self) -> np.ndarray:
        """(height, width, 3) camera-space ray directions with z = 1 (depth-scaled)."""
        u = np.arange(self.width, dtype=float)
        v = np.arange(self.height, dtype=float)
        d = np.empty((self.height, self.width, 3))
        d[..., 0] = -(u[None, :] - self.cx) / self.fx
        d[..., 1] = -(v[:, None] - self.cy) / self.fy
        d[..., 2] = 1.0
        d.setflags(write=False)
        return d


def camera_rotation(pitch_down_deg: float, yaw_deg: float = 0.0) -> np.ndarray:
    """R_world_camera of a camera looking along world +x turned by yaw, tilted down by pitch."""
    p, y = np.radians(pitch_down_deg), np.radians(yaw_deg)
    forward = np.array([np.cos(p) * np.cos(y), np.cos(p) * np.sin(y), -np.sin(p)])  # camera z
    up = np.array([np.sin(p) * np.cos(y), np.sin(p) * np.sin(y), np.cos(p)])  # camera y
    left = np.cross(up, forward)  # camera x = y cross z
    return np.column_stack([left, up, forward])


def load_camera(path: Path | str = DEFAULT_CAMERA) -> CameraModel:
    """A camera from a TOML file (see models/camera/kinect_head.toml)."""
    f = str(path)
    raw = read_toml(path, "camera")
    pose = raw.get("T_world_camera")
    if not isinstance(pose, dict) or "position" not in pose:
        raise ConfigError(f, "T_world_camera", "missing", "a table with position and quat or pitch_down_deg")
    try:
        if "quat" in pose:
            T = Pose(np.array(pose["position"], float), np.array(pose["quat"], float))
        else:
            R = camera_rotation(float(pose.get("pitch_down_deg", 0.0)), float(pose.get("yaw_deg", 0.0)))
            T = Pose(np.array(pose["position"], float), matrix_to_quat(R))
    except (TypeError, ValueError) as e:
        raise ConfigError(f, "T_world_camera", str(e), "position = [x, y, z], quat or angles") from None
    intr = raw.get("intrinsics", {})
    check_keys(
        f, "intrinsics", intr, ("width", "height", "fx", "fy", "cx", "cy", "min_depth_m", "max_depth_m")
    )
    try:
        return CameraModel(T, **intr, name=Path(path).stem)
    except (InvalidInputError, TypeError) as e:
        raise ConfigError(f, "intrinsics", str(e)) from None
