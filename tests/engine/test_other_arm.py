"""Each plan request carries where the other arm really is (the planner plans around it).

The backpack's first three goals move Baxter's right arm (the left strap,
ending over the person's left shoulder); the fourth plans the left arm. That
plan must keep clear of the right arm where it stopped, not of its home pose:
the planner otherwise keeps its last (at first: home) idea of the other arm.
The ports are small fakes (the engine's protocols); the template, the body
parts, the goals and the engine are the real ones.
"""

from __future__ import annotations

import numpy as np

from app.body.occupancy import OccupancyGrid
from app.body.person import PersonModel, Placement
from app.engine.episode import Episode, EpisodeSettings
from app.feasible.placements import BodySize, FeasibleSet, FeasibleSetParams, part_values_at
from app.learning.constraints import ConstraintModel
from app.planning.trajectory import time_parameterize
from app.planning.types import PlanRequest, PlanResult
from app.skeleton import SkeletonFrame
from app.tasks.loader import load_template
from app.vision.body_parts import body_state
from app.vision.pipeline import VisionUpdate
from app.vision.stop import StopTransition

HZ = 10
PLACEMENT = Placement(0.7, 0.0, 0.0)


class Person:
    """A standing person at PLACEMENT, tracked, still."""

    model = PersonModel(1.75, False)

    def __init__(self) -> None:
        self._next_t = 0.0

    def show(self, request, text: str) -> None:
        pass

    def frames_until(self, t: float) -> list[dict]:
        out = []
        while self._next_t <= t + 1e-9:
            out.append({"t": self._next_t})
            self._next_t += 1 / HZ
        return out

    def robot_state(self, moving: bool, gripper_positions: np.ndarray) -> None:
        pass

    def occupancy_grid(self, frame: SkeletonFrame) -> OccupancyGrid:
        return OccupancyGrid(frame.joints[:1].copy())


class Vision:
    noise_m = None

    def __init__(self) -> None:
        self._told = False

    def process(self, raw: dict) -> VisionUpdate:
        frame = SkeletonFrame(raw["t"], Person.model.skeleton(PLACEMENT), "world")
        tr = () if self._told else (StopTransition("user", raw["t"], "stopped"),)
        self._told = True
        return VisionUpdate(frame, None, None, body_state(frame), tr, ())

    def tick(self, now: float) -> list:
        return []

    def pre_motion(self, window_s: float, tolerance_m: float):
        return None


class Robot:
    """Each arm rests where its last trajectory ended."""

    def __init__(self) -> None:
        self.rest = {"left": np.full(7, 0.1), "right": np.full(7, -0.1)}
        self.moving: tuple[str, np.ndarray, float] | None = None

    def q(self, arm: str, t: float) -> np.ndarray:
        self.settle(t)
        return self.rest[arm].copy()

    def execute(self, arm, trajectory, t: float) -> None:
        self.moving = (arm, trajectory.sample(trajectory.duration)[0], t + trajectory.duration)

    def halt_all(self, t: float) -> float:
        return t

    def is_moving(self, t: float, arm: str | None = None) -> bool:
        self.settle(t)
        return self.moving is not None

    def settle(self, t: float) -> None:
        if self.moving is not None and t >= self.moving[2]:
            self.rest[self.moving[0]] = self.moving[1]
            self.moving = None

    def gripper_positions(self, t: float) -> np.ndarray:
        return np.zeros((2, 3))


class Planner:
    """Every goal reached by turning the first joint 0.3 rad; every request kept."""

    def __init__(self) -> None:
        self.requests: list[PlanRequest] = []

    def plan(self, request: PlanRequest) -> PlanResult:
        self.requests.append(request)
        path = np.stack([request.q_start, request.q_start + np.eye(7)[0] * 0.3])
        traj = time_parameterize(path, np.ones(7), np.full(7, 1000.0), 1.0)
        return PlanResult("ok", "", q_goal=path[-1], path=path, trajectory=traj)


def feasible_sets(template: str, body: BodySize) -> FeasibleSet:
    pts = np.array([[PLACEMENT.x, PLACEMENT.y, PLACEMENT.yaw]])
    every = np.ones(1, dtype=bool)
    values = part_values_at(Person.model, pts)
    return FeasibleSet(template, body, FeasibleSetParams(), pts, every, every, values)


def test_each_plan_request_carries_the_other_arms_actual_position():
    robot, planner = Robot(), Planner()
    episode = Episode(
        load_template("backpack"),
        Person(),
        robot,
        planner,
        Vision(),
        feasible_sets,
        ConstraintModel(),
        EpisodeSettings(),
    )
    t = 0.0
    while not episode.done and t < 120.0:
        t += 1 / HZ
        episode.tick(t)
    assert episode.outcome == "success"
    arms = [r.arm for r in planner.requests]
    assert arms == ["right"] * 3 + ["left"] * 3
    right_after = planner.requests[2].q_start + np.eye(7)[0] * 0.3  # where the left strap left it
    first_left = planner.requests[3]
    assert first_left.other_arm_q is not None
    np.testing.assert_allclose(first_left.other_arm_q, right_after)  # not its home, not its start
    for r in planner.requests[:3]:  # the left arm had not moved: where it stood from the start
        np.testing.assert_allclose(r.other_arm_q, np.full(7, 0.1))
