"""What the episode engine needs from the world, as small protocols.

The engine talks to the person's side (Baxter's screen and the skeleton
tracker), the vision, the robot and the planner (the paper's ``motion``), the
feasible sets and the user's constraints only through these,
so the same engine runs on the simulated user and Baxter, on a live tracker,
in the UI (planner in a worker process) and in batch runs (planner in
process).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Protocol, runtime_checkable

import numpy as np

from app.body.occupancy import OccupancyGrid
from app.body.parts import BodyState
from app.feasible.placements import BodySize, FeasibleSet
from app.learning.constraints import Constraint, ConstraintChange, InferenceRule
from app.planning.trajectory import JointTrajectory
from app.planning.types import PlanRequest, PlanResult
from app.requests import RepositioningRequest
from app.skeleton import SkeletonFrame
from app.vision.pipeline import VisionUpdate
from app.vision.stillness import PreMotion
from app.vision.watchdog import TrackerEvent


class UserSide(Protocol):
    """The person: what Baxter's screen shows them, and what the tracker sees of them."""

    def show(self, request: RepositioningRequest | None, text: str) -> None:
        """Put ``text`` on Baxter's screen (``request`` is None for plain messages)."""

    def frames_until(self, t: float) -> list[dict[str, Any]]:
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

    def payload(self) -> dict[str, Any]:
        return {"why": self.why, "message": self.message, "transient": self.transient}


class RobotSide(Protocol):
    """The robot (the paper's ``motion`` with the planner). A real one is also :class:`FaultReporting`."""

    def q(self, arm: str, t: float) -> np.ndarray: ...

    def execute(self, arm: str, trajectory: JointTrajectory, t: float) -> None: ...

    def halt_all(self, t: float) -> float: ...

    def is_moving(self, t: float, arm: str | None = None) -> bool: ...

    def settle(self, t: float) -> None: ...

    def gripper_positions(self, t: float) -> np.ndarray: ...


class SpeedScaledRobot(RobotSide, Protocol):
    """A robot whose arms' speed along their paths can be scaled (the safety monitor's, ISO/TS 15066)."""

    def qd(self, arm: str, t: float) -> np.ndarray:
        """(7,) joint velocities [rad/s] at t."""

    def speed_scale(self, arm: str) -> float:
        """The arm's speed scale in [0, 1]."""

    def set_speed_scale(self, arm: str, scale: float, t: float) -> None:
        """From t on, the arm follows its path at ``scale`` of the planned speed."""


@runtime_checkable
class FaultReporting(Protocol):
    """A robot that can refuse to move: the engine halts the arm at once on a fault and ends the
    episode, or holds it while a transient fault lasts."""

    def fault(self, t: float) -> RobotFaultReport | None: ...


class VisionPort(Protocol):
    """The paper's ``vision``: raw tracker frames in, the body, stop transitions and tracker events out
    (``app.vision.pipeline.VisionPipeline``)."""

    def process(self, raw: dict[str, Any]) -> VisionUpdate:
        """Validate one raw frame and update the stop detector and the watchdog; the update's
        transitions are per body part and for "user" (a request's answer is its part's move)."""

    def tick(self, now: float) -> list[TrackerEvent]:
        """The clock reached ``now`` [s]: "tracker_lost" when frames stopped coming."""

    @property
    def noise_m(self) -> float | None:
        """The tracker's measured noise [m], or None when not measured."""

    def noise_floor_m(self, part: str) -> float | None:
        """One body part's measured noise floor [m] (an arm's is its own: arms are noisier than the
        trunk), or None when not measured."""

    def pre_motion(self, window_s: float, tolerance_m: float) -> PreMotion | None:
        """The pre-motion stillness verdict over the last ``window_s`` [s], or None (then the engine
        tests the raw parts' spread)."""

    @property
    def rejected(self) -> dict[str, int]:
        """Frames rejected so far, per reason (the console's source line)."""

    @property
    def accepted(self) -> int:
        """Frames accepted so far."""


Update = tuple["ConstraintsPort", list[ConstraintChange]]
"""A learning step's result: the new constraints and what changed, in order."""


class ConstraintsPort(Protocol):
    """The paper's ``constraints``: one user's limits, learnt from stops short and relaxed when passed
    (``app.learning.constraints.ConstraintModel``, a frozen value: learning returns a new one)."""

    @property
    def constraints(self) -> tuple[Constraint, ...]: ...

    def active(self, rng: np.random.Generator, initial_confidence: float = 1.0) -> list[Constraint]:
        """The constraints to respect in this round (each drawn with its confidence)."""

    def relax(self, body: BodyState, margin_m: float = ..., margin_rad: float = ...) -> Update:
        """The user went past bounds by more than the margins: those bounds are relaxed."""

    def infer(
        self,
        request: RepositioningRequest,
        result: Any = None,
        body: BodyState | None = None,
        margin_m: float = ...,
        margin_rad: float = ...,
        rule: InferenceRule = ...,
        cause: str = ...,
    ) -> Update:
        """The user stopped short of ``request``: new or tightened bounds on its axis (``cause``: the
        reason's words when not a stop short)."""


class PlannerPort(Protocol):
    def plan(self, request: PlanRequest) -> PlanResult: ...


class FeasibleSets(Protocol):
    def __call__(self, template: str, body: BodySize) -> FeasibleSet: ...
