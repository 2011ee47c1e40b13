"""Whether ROS 1 is importable, and exactly what to install when it is not."""

from __future__ import annotations

import importlib.util

from app.errors import DressingError

DEBIAN_PACKAGES = (
    "python3-rospy",
    "python3-rosmaster",
    "python3-roslaunch",
    "python3-std-msgs",
    "python3-sensor-msgs",
    "python3-geometry-msgs",
    "python3-trajectory-msgs",
    "python3-tf2-msgs",
    "python3-tf2-ros",
    "python3-genpy",
    "python3-genmsg",
)
DIST_PACKAGES = "/usr/lib/python3/dist-packages"  # where Debian puts them
PTH_NAME = "dressing_ros.pth"  # appended to the venv's path: the venv's numpy must win
MODULES = ("rospy", "rosgraph", "genpy", "genmsg", "std_msgs", "sensor_msgs", "tf2_msgs")

INSTALL_HINT = (
    "ROS 1 is not installed or not visible to this Python. Run `make ros` (as root: it runs "
    f"`apt-get install -y {' '.join(DEBIAN_PACKAGES)}` and writes {PTH_NAME}, naming "
    f"{DIST_PACKAGES}, into the virtual environment's site-packages)"
)


class RosUnavailableError(DressingError):
    """ROS 1 (rospy and the message packages) cannot be imported."""


def missing_modules() -> list[str]:
    """The ROS modules that cannot be imported here ([] when ROS is usable)."""
    return [m for m in MODULES if importlib.util.find_spec(m) is None]


def ros_available() -> bool:
    return not missing_modules()


def require_ros() -> None:
    """Raise :class:`RosUnavailableError` naming what is missing and what to install."""
    missing = missing_modules()
    if missing:
        raise RosUnavailableError(f"{INSTALL_HINT}; missing modules: {', '.join(missing)}")
