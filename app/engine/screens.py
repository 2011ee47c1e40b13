"""A user side whose prompts also go to more screens (Baxter's head display over ROS)."""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import Any

import numpy as np

from app.body.occupancy import OccupancyGrid
from app.engine.ports import UserSide
from app.requests import RepositioningRequest
from app.skeleton import SkeletonFrame

Screen = Callable[[RepositioningRequest | None, str], None]


class WithScreens:
    """``user`` (any UserSide), with every ``show`` also handed to each of ``screens``."""

    def __init__(self, user: UserSide, screens: Sequence[Screen]):
        self.user, self.screens = user, list(screens)

    def show(self, request: RepositioningRequest | None, text: str) -> None:
        self.user.show(request, text)
        for screen in self.screens:
            screen(request, text)

    def frames_until(self, t: float) -> list[dict[str, Any]]:
        return self.user.frames_until(t)

    def robot_state(self, moving: bool, gripper_positions: np.ndarray) -> None:
        self.user.robot_state(moving, gripper_positions)

    def occupancy_grid(self, frame: SkeletonFrame) -> OccupancyGrid:
        return self.user.occupancy_grid(frame)

    def __getattr__(self, name: str) -> Any:  # the runner's extras (set_placement, text, ...) reach the user
        return getattr(self.user, name)
