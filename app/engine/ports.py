"""What the episode engine needs from the world, as small protocols.

The engine talks to the person's side (Baxter's screen and the skeleton
tracker), the robot, the planner and the feasible sets only through these,
so the same engine runs on the simulated user and Baxter, on a live tracker,
in the UI (planner in a worker process) and in batch runs (planner in
process).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol

import numpy as np

from app.body.occupancy import OccupancyGrid
from app.feasible.placements import BodySize, FeasibleSet
from app.planning.trajectory import JointTrajectory
from app.planning.types import PlanRequest, PlanResult
from app.requests import RepositioningRequest
from app.skeleton import SkeletonFrame


class UserSide(Protocol):
    """The person: what Baxter's screen shows them, and what the tracker sees of them."""

    def show(self, request: RepositioningRequest | None, text: str) -> None:
        """Put ``text`` on Baxter's screen (``request`` is None for plain messages)."""

    def frames_until(self, t: float) -> list[dict]:
        """Raw tracker frames (DESIGN section 4 format) with times up to t [s]."""

    def robot_state(self, moving: bool, gripper_positions: np.ndarray) -> None:
        """Tell the person's side what the robot is doing (for simulation: fidgets, occlusion)."""

    def occupancy_grid(self, frame: SkeletonFrame) -> OccupancyGrid:
        """The person (and wheelchair) as voxels in world, for planning around them."""


@dataclass(frozen=True)
class RobotFaultReport:
    """Why the robot must not move now (from a real robot's ``fault(t)``)."""

    why: str
    """A short kind: "estop", "disabled", "robot_error", "master_lost", "joint_states_quiet", ..."""
    message: str
    """In words, for the operator."""
    transient: bool = False
    """It may clear by itself (a stream went quiet): the engine holds and goes on after it."""

    def payload(self) -> dict:
        return {"why": self.why, "message": self.message, "transient": self.transient}


class RobotSide(Protocol):
    """The robot. A real one also has ``fault(t) -> RobotFaultReport | None``: the engine halts the
    arm at once on a fault and ends the episode, or holds it while a transient fault lasts."""

    def q(self, arm: str, t: float) -> np.ndarray: ...

    def execute(self, arm: str, trajectory: JointTrajectory, t: float) -> None: ...

    def halt_all(self, t: float) -> float: ...

    def is_moving(self, t: float, arm: str | None = None) -> bool: ...

    def settle(self, t: float) -> None: ...

    def gripper_positions(self, t: float) -> np.ndarray: ...


class PlannerPort(Protocol):
    def plan(self, request: PlanRequest) -> PlanResult: ...


class FeasibleSets(Protocol):
    def __call__(self, template: str, body: BodySize) -> FeasibleSet: ...
