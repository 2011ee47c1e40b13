"""Small fakes of the episode engine's ports (``app.engine.ports``), shared by the engine's tests.

A person who stands at a placement and is tracked or not, still or fidgeting (and, if asked,
lowers the head as far as they can); a vision that reports that person, "user" (and the parts
``parts_moving``) stopped or moving as the test says (and moving for the frame the head went
lower, stopped at the next), and the tracker lost after 0.5 s without frames; a robot whose
arms move along a trajectory for its duration and rest where it stopped; a planner that answers
what the test says. The templates, the body-part rule, the
constraints, the pose selection and the request planning stay the real ones.

Tests get them through the ``engine_run`` fixture: ``engine_run(...)`` builds an
:class:`~app.engine.episode.Episode` on fresh fakes and returns a :class:`Run` that drives
simulated time.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import pytest

from app.body.occupancy import OccupancyGrid
from app.body.person import PersonModel, Placement
from app.engine import events as ev
from app.engine.episode import Episode, EpisodeSettings
from app.engine.ports import RobotFaultReport
from app.feasible.placements import BodySize, FeasibleSet, FeasibleSetParams, part_values_at
from app.learning.constraints import ConstraintModel
from app.planning.trajectory import JointTrajectory, time_parameterize
from app.planning.types import PlanRequest, PlanResult, PlanStatus
from app.requests import RepositioningRequest
from app.skeleton import SkeletonFrame
from app.tasks.loader import load_template
from app.vision.body_parts import body_state
from app.vision.pipeline import VisionUpdate
from app.vision.stop import StopState, StopTransition

HZ = 10  # frames and ticks per second [1/s]
PLACEMENT = (0.65, 0.0, 0.0)  # [m, m, rad] where the person stands
Sets = Callable[[str, BodySize], FeasibleSet]


class Person:
    """The user side: where the person stands, whether the tracker sees them, what the screen says.

    ``floor_dz`` [m] (< 0): the person lowers the body above the knees when asked to lower the
    head, at most that far (a hidden limit); None: such a request is not followed.
    """

    def __init__(
        self,
        height_m: float = 1.7,
        placement: tuple[float, float, float] = PLACEMENT,
        floor_dz: float | None = None,
    ) -> None:
        self.model = PersonModel(height_m, False)
        self.placement = Placement(*placement)
        self.tracked = True
        self.fidget_m = 0.0  # [m] a sway the stop detector misses but the pre-motion test sees
        self.floor_dz = floor_dz
        self.dz = 0.0  # [m] how far the person has lowered the head (knees bent)
        self.screen: list[str] = []
        self._next_t = 0.0

    def show(self, request: RepositioningRequest | None, text: str) -> None:
        self.screen.append(text)
        lower = request is not None and request.part == "head" and request.action == "down"
        if lower and request is not None and self.floor_dz is not None:
            self.dz = max(self.floor_dz, self.dz - request.amount)

    def frames_until(self, t: float) -> list[dict[str, float]]:
        out = []
        while self._next_t <= t + 1e-9:
            if self.tracked:
                out.append({"t": self._next_t})
            self._next_t += 1 / HZ
        return out

    def robot_state(self, moving: bool, gripper_positions: np.ndarray) -> None:
        pass

    def occupancy_grid(self, frame: SkeletonFrame) -> OccupancyGrid:
        return OccupancyGrid(frame.joints[:1].copy())  # one voxel: the planner is a fake

    def frame(self, t: float) -> SkeletonFrame:
        sway = self.fidget_m * (1 if int(round(t * HZ)) % 2 else -1)
        p = self.placement
        joints = self.model.skeleton(Placement(p.x + sway, p.y, p.yaw))
        joints[:, 2] += self.dz * (joints[:, 2] > 0.6)  # knees bent: everything above them lower
        return SkeletonFrame(t, joints, "world")


class Vision:
    """The vision port: the person's frames, "user" stopped or moving as the test says, loss after 0.5 s."""

    noise_m = None

    def __init__(self, person: Person) -> None:
        self.person = person
        self.moving = False
        self.parts_moving: tuple[str, ...] = ()  # parts reported moving with the user (then stopped)
        self._reported: bool | None = None  # the last "moving" state reported
        self._last_t: float | None = None
        self._lost = False
        self._dz = person.dz  # the head's lowering last seen: a change is a move, then a stop

    def process(self, raw: dict[str, float]) -> VisionUpdate:
        t = raw["t"]
        frame = self.person.frame(t)
        transitions: tuple[StopTransition, ...] = ()
        lowered, self._dz = self.person.dz != self._dz, self.person.dz
        moving = self.moving or lowered
        if self._reported is not moving:
            self._reported = moving
            state: StopState = "moving" if moving else "stopped"
            parts = tuple(StopTransition(p, t, state) for p in self.parts_moving)
            transitions = (*parts, StopTransition("user", t, state))
        back = ("tracker_back",) if self._lost else ()
        self._lost, self._last_t = False, t
        return VisionUpdate(frame, None, None, body_state(frame), transitions, back)

    def tick(self, now: float) -> list[str]:
        if self._last_t is not None and not self._lost and now - self._last_t > 0.5:
            self._lost = True
            return ["tracker_lost"]
        return []

    def noise_floor_m(self, part: str) -> None:
        return None

    def pre_motion(self, window_s: float, tolerance_m: float) -> None:
        return None  # the engine tests the raw parts' spread


class Robot:
    """The robot port: an arm follows its trajectory for the trajectory's duration and rests where
    it ended; a halt stops it at once where it is; ``report`` is the fault the robot reports."""

    def __init__(self, rest: dict[str, np.ndarray] | None = None) -> None:
        self.rest = rest or {"left": np.zeros(7), "right": np.zeros(7)}
        self.moving: tuple[str, JointTrajectory, float] | None = None  # (arm, trajectory, start time)
        self.halts = 0
        self.report: RobotFaultReport | None = None

    def q(self, arm: str, t: float) -> np.ndarray:
        self.settle(t)
        if self.moving is not None and self.moving[0] == arm:
            _, trajectory, t0 = self.moving
            return trajectory.sample(t - t0)[0]
        return self.rest[arm].copy()

    def execute(self, arm: str, trajectory: JointTrajectory, t: float) -> None:
        self.moving = (arm, trajectory, t)

    def halt_all(self, t: float) -> float:
        if self.moving is not None:
            arm, trajectory, t0 = self.moving
            self.rest[arm], self.moving = trajectory.sample(min(t - t0, trajectory.duration))[0], None
        self.halts += 1
        return t

    def is_moving(self, t: float, arm: str | None = None) -> bool:
        self.settle(t)
        return self.moving is not None and arm in (None, self.moving[0])

    def settle(self, t: float) -> None:
        if self.moving is not None and t >= self.moving[2] + self.moving[1].duration:
            arm, trajectory, _ = self.moving
            self.rest[arm], self.moving = trajectory.sample(trajectory.duration)[0], None

    def gripper_positions(self, t: float) -> np.ndarray:
        return np.zeros((2, 3))

    def fault(self, t: float) -> RobotFaultReport | None:
        return self.report


@dataclass
class Planner:
    """The planner port: each request gets the next status of ``answers`` (the last one repeats);
    "ok" turns the first joint by ``seconds`` rad at 1 rad/s from the request's start."""

    answers: tuple[PlanStatus, ...] = ("ok",)
    seconds: float = 2.0
    requests: list[PlanRequest] = field(default_factory=list)

    def plan(self, request: PlanRequest) -> PlanResult:
        status = self.answers[min(len(self.requests), len(self.answers) - 1)]
        self.requests.append(request)
        if status != "ok":
            return PlanResult.failure(status, f"the fake planner says {status}")
        path = np.stack([request.q_start, request.q_start + np.eye(7)[0] * self.seconds])
        traj = time_parameterize(path, np.ones(7), np.full(7, 1000.0), 1.0)
        return PlanResult("ok", "", q_goal=path[-1], path=path, trajectory=traj)


def feasible_set(placements: Sequence[tuple[float, float, float]], height_m: float = 1.7) -> Sets:
    """P over the given placements, each of them feasible and robust (none: an empty P)."""
    pts = np.array(placements, dtype=float).reshape(-1, 3)
    every = np.ones(len(pts), dtype=bool)
    values = part_values_at(PersonModel(height_m, False), pts)

    def sets(template: str, body: BodySize) -> FeasibleSet:
        return FeasibleSet(template, body, FeasibleSetParams(), pts, every, every, values)

    return sets


@dataclass
class Run:
    """An episode on the fakes, driven one tick (1/HZ s of simulated time) at a time."""

    episode: Episode
    person: Person
    vision: Vision
    robot: Robot
    planner: Planner
    t: float = 0.0

    def advance(self, seconds: float) -> None:
        for _ in range(int(round(seconds * HZ))):
            self.t += 1 / HZ
            self.episode.tick(self.t)
            if self.episode.done:
                return

    def until_done(self, limit_s: float = 400.0) -> None:
        self.advance(limit_s)
        assert self.episode.done, f"still {self.episode.phase} after {limit_s} s"

    def events(self, cls: type[Any]) -> list[Any]:
        return [e for e in self.episode.events if isinstance(e, cls)]

    @property
    def finished(self) -> ev.EpisodeFinished:
        (e,) = self.events(ev.EpisodeFinished)
        return e


def make_run(
    template: str = "hat",
    *,
    answers: Sequence[PlanStatus] = ("ok",),
    placements: Sequence[tuple[float, float, float]] = (PLACEMENT, (0.95, 0.0, 0.0)),
    sets: Sets | None = None,
    constraints: ConstraintModel | None = None,
    plan_seconds: float = 2.0,
    person: Person | None = None,
    robot: Robot | None = None,
    **settings: Any,
) -> Run:
    """An episode of ``template`` on fresh fakes (``person``, ``robot`` if given); ``sets`` (else
    every one of ``placements``) is the feasible set; ``settings``: EpisodeSettings' fields."""
    person = person or Person()
    vision, robot, planner = Vision(person), robot or Robot(), Planner(tuple(answers), plan_seconds)
    episode = Episode(
        load_template(template),
        person,
        robot,
        planner,
        vision,
        sets or feasible_set(placements),
        constraints or ConstraintModel(),
        EpisodeSettings(**settings),
    )
    return Run(episode, person, vision, robot, planner)


@pytest.fixture
def engine_run() -> Callable[..., Run]:
    """``engine_run(template="hat", *, answers, placements, sets, constraints, plan_seconds, person,
    robot, **settings)``: an episode on the fakes (:func:`make_run`)."""
    return make_run


@pytest.fixture
def fake_person() -> type[Person]:
    """The fake person's class: ``fake_person(height_m, placement, floor_dz)``."""
    return Person


@pytest.fixture
def fake_robot() -> type[Robot]:
    """The fake robot's class: ``fake_robot(rest={"left": q, "right": q})``."""
    return Robot


@pytest.fixture
def fake_sets() -> Callable[..., Sets]:
    """``fake_sets(placements, height_m=1.7)``: a feasible set of every one of ``placements``."""
    return feasible_set
