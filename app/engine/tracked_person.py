"""The person side of a real session: a live tracker, screens, and the person as voxels.

:class:`TrackedPerson` is the engine's ``UserSide`` when a real person is in
front of the robot: frames come from a live tracker
(:class:`~app.vision.live_tracker.LiveTracker`), prompts go to every screen
given (Baxter's head display over ROS, the app's own screen view), and the
occupancy grid is built from the tracked skeleton's capsules (DESIGN
section 3).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence

import numpy as np

from app.body.occupancy import OccupancyGrid
from app.errors import InvalidInputError
from app.requests import RepositioningRequest
from app.skeleton import SkeletonFrame


class TrackedPerson:
    def __init__(
        self,
        tracker,
        screens: Sequence[Callable[[RepositioningRequest | None, str], None]] = (),
        resolution: float = 0.02,
    ):
        self.tracker = tracker
        self.screens = list(screens)
        self.resolution = resolution  # [m] voxel size of the occupancy grid

    def show(self, request: RepositioningRequest | None, text: str) -> None:
        for screen in self.screens:
            screen(request, text)

    def frames_until(self, t: float) -> list:
        return self.tracker.frames_until(t)

    def robot_state(self, moving: bool, gripper_positions: np.ndarray) -> None:
        pass  # a real person sees the robot for themselves

    def occupancy_grid(self, frame: SkeletonFrame) -> OccupancyGrid:
        from app.body.capsules import skeleton_grid

        if frame.frame != "world":
            raise InvalidInputError("occupancy_grid needs a frame in world (convert it with the camera)")
        return skeleton_grid(frame.joints, self.resolution)


class WithScreens:
    """A user side whose prompts also go to more screens (Baxter's head display over ROS)."""

    def __init__(self, user, screens: Sequence[Callable[[RepositioningRequest | None, str], None]]):
        self.user, self.screens = user, list(screens)

    def show(self, request: RepositioningRequest | None, text: str) -> None:
        self.user.show(request, text)
        for screen in self.screens:
            screen(request, text)

    def frames_until(self, t: float) -> list:
        return self.user.frames_until(t)

    def robot_state(self, moving: bool, gripper_positions: np.ndarray) -> None:
        self.user.robot_state(moving, gripper_positions)

    def occupancy_grid(self, frame: SkeletonFrame) -> OccupancyGrid:
        return self.user.occupancy_grid(frame)
