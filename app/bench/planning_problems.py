"""The planning benchmark's fixed problems and their offline reachability.

A problem is the hat goal for one person (height, standing or seated in a
wheelchair) at one placement in front of the robot, with that person's own
occupancy grid (capsules + wheelchair boxes, 2 cm voxels, 5 cm margin), the
right arm starting at its home configuration.

The hat goal is the product's own: the goal of ``models/tasks/hat.toml``
(the right gripper pointing straight out, 0.21 m above the head joint, i.e.
about 10 cm above the crown as in the paper: "for a 1.8 m tall person, a
goal position of 10 cm above the head becomes 1.9 m"), instantiated on the
head joint with the person's yaw (the template's "upright" reference). 10 cm
above the head *joint* would put the gripper inside the grid's head capsule
(radius 0.052 H + 5 cm margin): every such goal is "in_collision".

Reachable or not is decided offline, once per problem, by a generous IK
(many restarts, a long budget) against the problem's grid as the planner
sees it (padded, ``app.planning.padding``); the answer is
cached on disk (``cache_dir()``), keyed by the problems and by the source
of the IK, the collision model and the body model, so a change of any of
them recomputes it.
"""

from __future__ import annotations

import contextlib
import hashlib
import json
from dataclasses import dataclass
from functools import cache
from pathlib import Path
from typing import TYPE_CHECKING, Any, TypedDict

import numpy as np

from app.body.capsules import skeleton_grid
from app.body.occupancy import OccupancyGrid
from app.body.person import PersonModel, Placement, wheelchair
from app.geometry import Pose, quat_from_yaw
from app.paths import cache_dir, write_text_atomic
from app.skeleton import JOINT_INDEX
from app.tasks.goals import PoseGoal
from app.tasks.loader import load_template
from app.tasks.template import TemplateGoal

if TYPE_CHECKING:
    from app.planning.planner import Planner

HAT_TEMPLATE = "hat"

HEIGHTS = (1.55, 1.65, 1.75, 1.85, 1.95)  # [m]
XS = (1.0, 1.15, 1.3)  # [m] distance of the person's feet from the robot
YS = (-0.3, 0.0, 0.3)  # [m]
YAWS = (0.0, 0.5)  # [rad]
QUICK = (  # two reachable, two not (with the models of this commit)
    (1.55, False, 1.0, -0.2, 0.0),
    (1.65, True, 1.0, -0.3, 0.0),
    (1.95, False, 1.3, 0.0, 0.0),
    (1.75, True, 1.15, 0.2, 0.0),
)


class IKBudget(TypedDict):
    """The IK settings the offline reachability answer uses (the cache key holds them)."""

    max_restarts: int
    time_budget_s: float  # [s]
    table_seeds: int


GENEROUS_IK: IKBudget = {"max_restarts": 400, "time_budget_s": 3.0, "table_seeds": 40}
QUICK_IK: IKBudget = {"max_restarts": 150, "time_budget_s": 1.0, "table_seeds": 40}  # --quick: a smoke test
SOURCES = ("app/robot/ik.py", "app/robot/collision.py", "app/body/capsules.py", "app/body/person.py")
ROOT = Path(__file__).resolve().parents[2]


@dataclass(frozen=True)
class Problem:
    """One benchmark problem."""

    index: int
    height_m: float  # [m]
    seated: bool
    placement: Placement
    grid: OccupancyGrid
    """The person (and wheelchair) as voxels in world."""
    goal: PoseGoal
    arm: str = "right"
    """Baxter's arm that plans (the goal's)."""
    q_start: np.ndarray | None = None
    """(7,) start [rad]; None: the arm's home."""
    q_goal: np.ndarray | None = None
    """(7,) the goal configuration whose straight segment from the start collides (hard set only)."""
    known_solution: bool = True
    """A collision-free path is known (hard set: found offline; see ``app.bench.planning_hard``)."""
    label: str = ""
    """Task and goal ("backpack#2"), for the hard set."""

    def start(self, home: np.ndarray) -> np.ndarray:
        """The start configuration, ``home`` being the arm's home."""
        return home if self.q_start is None else self.q_start

    @property
    def name(self) -> str:
        p = self.placement
        pose = "seated" if self.seated else "standing"
        what = f"{self.label} " if self.label else ""
        return f"{what}{self.height_m:.2f}m {pose} at ({p.x:.2f}, {p.y:+.2f}, yaw {p.yaw:+.1f})"


@cache
def _hat() -> TemplateGoal:
    return load_template(HAT_TEMPLATE).goals[0]


def hat_goal(joints: np.ndarray, yaw: float) -> PoseGoal:
    """The template's hat goal for a person whose head joint is in ``joints``, turned by ``yaw``."""
    goal = _hat()
    T_world_head = Pose(joints[JOINT_INDEX["head"]], quat_from_yaw(yaw))  # "upright" reference
    return PoseGoal(goal.arm, T_world_head.compose(goal.T_part_gripper), goal.tolerance, "hat")


def make_problem(index: int, height_m: float, seated: bool, x: float, y: float, yaw: float) -> Problem:
    person = PersonModel(height_m, seated)
    placement = Placement(x, y, yaw)
    joints = person.skeleton(placement)
    boxes = wheelchair().boxes if seated else ()
    grid = skeleton_grid(joints, boxes=boxes, box_frame=placement if seated else None)
    return Problem(index, height_m, seated, placement, grid, hat_goal(joints, yaw))


def suite(quick: bool = False) -> list[Problem]:
    """The fixed problems: a grid of heights, postures and placements (or 4 for ``quick``)."""
    if quick:
        specs = list(QUICK)
    else:
        specs = [
            (h, seated, x, y, yaw)
            for h in HEIGHTS
            for seated in (False, True)
            for x in XS
            for y in YS
            for yaw in YAWS
        ]
    return [make_problem(i, *s) for i, s in enumerate(specs)]


def _cache_key(problems: list[Problem], settings: dict[str, Any]) -> str:
    h = hashlib.sha256(json.dumps(settings, sort_keys=True).encode())
    for rel in (*SOURCES, "models/robot/baxter.toml", "models/tasks/hat.toml"):
        h.update((ROOT / rel).read_bytes())
    for p in problems:
        h.update(np.array([p.height_m, p.seated, *p.placement.as_array(), *p.goal.pose.as_list()]).tobytes())
    return h.hexdigest()[:16]


def reachability(
    problems: list[Problem], planner: Planner, quick: bool = False
) -> tuple[dict[int, str], str]:
    """IK status per problem index from the generous offline IK, and how it was obtained."""
    settings = QUICK_IK if quick else GENEROUS_IK
    padding = {"padding_voxels": planner.settings.padding_voxels}
    path = cache_dir() / f"planning_bench_reach_{_cache_key(problems, {**settings, **padding})}.json"
    if path.is_file():
        try:
            cached = {int(k): v for k, v in json.loads(path.read_text()).items()}
            return cached, f"generous IK {settings}, cached in {path.name}"
        except (OSError, ValueError):
            pass
    from app.robot.ik import IKSettings, IKSolver

    checker = planner.checker("right")
    solver = IKSolver(checker.arm, checker, IKSettings(**settings))
    out: dict[int, str] = {}
    for p in problems:
        planner.set_environment("right", p.grid, None)
        out[p.index] = solver.solve(p.goal, seed=12345, q_hint=checker.arm.home).status
    with contextlib.suppress(OSError):  # a read-only cache: the answers are not kept
        write_text_atomic(path, json.dumps(out))
    return out, f"generous IK {settings}, computed now"
