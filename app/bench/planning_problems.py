"""The planning benchmark's fixed problems and their offline reachability.

A problem is the hat goal for one person (height, standing or seated in a
wheelchair) at one placement in front of the robot, with that person's own
occupancy grid (capsules + wheelchair boxes, 2 cm voxels, 5 cm margin), the
right arm starting at its home configuration.

The hat goal: the right gripper pointing straight out (quat (0, 0.707, 0,
0.707): its approach axis along world +x) 10 cm above the top of the head,
as in the paper ("for a 1.8 m tall person, a goal position of 10 cm above
the head becomes 1.9 m"). The top of the head is the OpenNI head joint (the
centre of the head) plus ``(1 - HEAD_CENTRE) * H``. 10 cm above the head
*joint* would put the gripper inside the grid's head capsule (radius
0.052 H + 5 cm margin), which no IK can leave: every such goal is
"in_collision".

Reachable or not is decided offline, once per problem, by a generous IK
(many restarts, a long budget) against the problem's grid as the planner
sees it (padded, ``app.planning.padding``); the answer is
cached on disk (``cache_dir()``), keyed by the problems and by the source
of the IK, the collision model and the body model, so a change of any of
them recomputes it.
"""

from __future__ import annotations

import hashlib
import json
import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from app.body.capsules import skeleton_grid
from app.body.occupancy import OccupancyGrid
from app.body.person import HEAD_CENTRE, PersonModel, Placement, wheelchair
from app.geometry import Pose
from app.goals import PoseGoal
from app.robot.seeds import cache_dir
from app.skeleton import JOINT_INDEX

HAT_QUAT = (0.0, 0.70710678, 0.0, 0.70710678)
HAT_TOLERANCE = (0.02, 0.02, 0.02, 0.05, 0.05, 0.05, 0.05)
HAT_ABOVE_CROWN = 0.10  # [m]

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

GENEROUS_IK = {"max_restarts": 400, "time_budget_s": 3.0, "table_seeds": 40}
QUICK_IK = {"max_restarts": 150, "time_budget_s": 1.0, "table_seeds": 40}  # --quick: a smoke test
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

    @property
    def name(self) -> str:
        p = self.placement
        pose = "seated" if self.seated else "standing"
        return f"{self.height_m:.2f}m {pose} at ({p.x:.2f}, {p.y:+.2f}, yaw {p.yaw:+.1f})"


def hat_goal(joints: np.ndarray, height_m: float) -> PoseGoal:
    """The right gripper 10 cm above the top of the head, pointing straight out."""
    head = joints[JOINT_INDEX["head"]]
    crown = head[2] + (1.0 - HEAD_CENTRE) * height_m
    pose = Pose(np.array([head[0], head[1], crown + HAT_ABOVE_CROWN]), np.array(HAT_QUAT))
    return PoseGoal("right", pose, np.array(HAT_TOLERANCE), "hat")


def make_problem(index: int, height_m: float, seated: bool, x: float, y: float, yaw: float) -> Problem:
    person = PersonModel(height_m, seated)
    placement = Placement(x, y, yaw)
    joints = person.skeleton(placement)
    boxes = wheelchair().boxes if seated else ()
    grid = skeleton_grid(joints, boxes=boxes, box_frame=placement if seated else None)
    return Problem(index, height_m, seated, placement, grid, hat_goal(joints, height_m))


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


def _cache_key(problems: list[Problem], settings: dict) -> str:
    h = hashlib.sha256(json.dumps(settings, sort_keys=True).encode())
    for rel in (*SOURCES, "models/robot/baxter.toml"):
        h.update((ROOT / rel).read_bytes())
    for p in problems:
        h.update(np.array([p.height_m, p.seated, *p.placement.as_array(), *p.goal.pose.as_list()]).tobytes())
    return h.hexdigest()[:16]


def reachability(problems: list[Problem], planner: object, quick: bool = False) -> tuple[dict[int, str], str]:
    """IK status per problem index from the generous offline IK, and how it was obtained."""
    settings = QUICK_IK if quick else GENEROUS_IK
    padding = {"padding_voxels": planner.settings.padding_voxels}  # type: ignore[attr-defined]
    path = cache_dir() / f"planning_bench_reach_{_cache_key(problems, {**settings, **padding})}.json"
    if path.is_file():
        try:
            cached = {int(k): v for k, v in json.loads(path.read_text()).items()}
            return cached, f"generous IK {settings}, cached in {path.name}"
        except (OSError, ValueError):
            pass
    from app.robot.ik import IKSettings, IKSolver

    checker = planner.checker("right")  # type: ignore[attr-defined]
    solver = IKSolver(checker.arm, checker, IKSettings(**settings))
    out: dict[int, str] = {}
    for p in problems:
        planner.set_environment("right", p.grid, None)  # type: ignore[attr-defined]
        out[p.index] = solver.solve(p.goal, seed=12345, q_hint=checker.arm.home).status
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        tmp = path.with_suffix(f".{os.getpid()}.tmp")
        tmp.write_text(json.dumps(out))
        os.replace(tmp, path)
    except OSError:
        pass
    return out, f"generous IK {settings}, computed now"
