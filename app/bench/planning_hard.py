"""The hard planning problems (``bench planning --set hard``): the straight segment hits the person.

Built from the product's own parts: the goals of ``models/tasks/jacket_sleeve.toml``
and ``models/tasks/backpack.toml`` (sleeve and strap goals close to the body),
instantiated by the vision module's rule (``body_state``) on the body model
(``app.body.person``) of the shipped profiles' sizes (1.62 and 1.83 m, from
``models/users``, and 1.72 m between them), standing and seated in the
wheelchair (its boxes in the grid), with the arms as the task wants them
(``[posture.seated]``: the arms lifted forwards off the armrests) or, for
standing people, lifted by an up request (shoulder flexion 40 degrees); at
placements in front of Baxter where the templates say their goals are served.
The goals of a task are taken in order, as the engine does: the first starts
at the arm's home, each next one where the previous goal left the arm.

A candidate is kept only when its straight joint-space segment, from the start
to the goal configuration (``q_goal``: the collision-aware IK's solution of
the goal seeded at the start, as the planner's own first try), collides with
the person's grid as given (not only its padding), checked at the planner's
re-check density. Other IK solutions of the goal may still have a free
straight segment (the planner tries them); the report counts how each
problem was answered (``plan_methods``).

"Has a solution" is decided offline, once per problem, and cached on disk
(``cache_dir()``, keyed by the problems and the sources of the IK, the
collision model, the body model, the planner's checks and the templates): a
long RRT-Connect search (``OFFLINE_BUDGET_S`` of CPU time) from the start to
``q_goal`` against the grid as the planner sees it (padded), its path then
re-checked densely; a problem with such a path has a known collision-free
solution. ``success_rate`` counts only those.
"""

from __future__ import annotations

import contextlib
import hashlib
import json
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from app.bench.planning_problems import Problem
from app.body.capsules import skeleton_grid
from app.body.occupancy import OccupancyGrid
from app.body.person import ArmPose, PersonModel, Placement, wheelchair
from app.feasible.placements import posture_arms
from app.paths import cache_dir, write_text_atomic
from app.skeleton import SkeletonFrame
from app.tasks.goals import PoseGoal
from app.tasks.loader import load_template
from app.tasks.template import instantiate
from app.vision.body_parts import body_state

TEMPLATES = ("jacket_sleeve", "backpack")
HEIGHTS = (1.62, 1.72, 1.83)  # [m] the shipped profiles' sizes (short, tall) and one between
XS = (0.7, 0.8, 0.9)  # [m] where the templates' goals are served (see their comments)
YS = (-0.1, 0.0, 0.1)  # [m]
YAWS = (0.0, 0.3)  # [rad]
RAISED = ArmPose(flexion=np.radians(40.0), abduction=0.2, elbow=0.3)
"""A standing person's arm after an up request (shoulder flexion 40 deg)."""
QUICK = (  # (template, height, seated, raised, x, y, yaw): a few hard problems for the test suite
    ("backpack", 1.83, False, False, 0.8, 0.1, 0.0),
    ("jacket_sleeve", 1.83, True, False, 0.7, -0.1, 0.0),
)
OFFLINE_BUDGET_S = 10.0  # [s] CPU time of the offline RRT-Connect search per problem
GENEROUS_IK: dict[str, Any] = {"max_restarts": 400, "time_budget_s": 3.0, "table_seeds": 40}
SOURCES = (
    "app/robot/ik.py",
    "app/robot/collision.py",
    "app/body/capsules.py",
    "app/body/person.py",
    "app/planning/recheck.py",
    "app/planning/padding.py",
    "app/bench/planning_hard.py",
    "models/robot/baxter.toml",
    *(f"models/tasks/{t}.toml" for t in TEMPLATES),
)
ROOT = Path(__file__).resolve().parents[2]


@dataclass(frozen=True)
class Spec:
    """One person at one placement doing one task."""

    template: str
    height_m: float
    seated: bool
    raised: bool
    """Standing with the arms lifted by an up request (:data:`RAISED`); seated people always lift
    them as the template's posture says."""
    x: float
    y: float
    yaw: float

    def arms(self) -> tuple[ArmPose | None, ArmPose | None]:
        if self.raised and not self.seated:
            return RAISED, RAISED
        return posture_arms(load_template(self.template), self.seated)


def specs(quick: bool = False) -> list[Spec]:
    if quick:
        return [Spec(*s) for s in QUICK]
    out = []
    for t in TEMPLATES:
        for h in HEIGHTS:
            for seated, raised in ((False, False), (False, True), (True, False)):
                for x in XS:
                    for y in YS:
                        for yaw in YAWS:
                            out.append(Spec(t, h, seated, raised, x, y, yaw))
    return out


def _scene(spec: Spec) -> tuple[Placement, OccupancyGrid, tuple[PoseGoal, ...]]:
    person = PersonModel(spec.height_m, spec.seated)
    placement = Placement(spec.x, spec.y, spec.yaw)
    joints = person.skeleton(placement, *spec.arms())
    boxes = wheelchair().boxes if spec.seated else ()
    grid = skeleton_grid(joints, boxes=boxes, box_frame=placement if spec.seated else None)
    goals = instantiate(load_template(spec.template), body_state(SkeletonFrame(0.0, joints)))
    return placement, grid, goals


def _cache_key(all_specs: list[Spec]) -> str:
    h = hashlib.sha256(json.dumps([OFFLINE_BUDGET_S, GENEROUS_IK], sort_keys=True).encode())
    for rel in SOURCES:
        h.update((ROOT / rel).read_bytes())
    h.update(repr(all_specs).encode())
    return h.hexdigest()[:16]


def hits_person(exact: Any, qa: np.ndarray, qb: np.ndarray, fk: Any, settings: Any) -> bool:
    """Whether the straight segment qa -> qb, sampled at ``settings``' density, puts the arm into the
    person's grid (or the wheelchair's boxes in it) on ``exact``, a checker holding the grid as given."""
    from app.planning.recheck import segment_samples
    from app.robot.collision import PERSON

    for q in segment_samples(qa, qb, fk, settings):
        if not exact.is_valid(q) and any(PERSON in pair for pair in exact.collisions(q)):
            return True
    return False


def _offline(all_specs: list[Spec], planner: Any) -> list[dict[str, Any]]:
    """Per kept problem: spec index, goal index, arm, q_start, q_goal, solved offline."""
    from app.planning.ompl_rrt import rrt_connect
    from app.robot.collision import CollisionChecker
    from app.robot.ik import IKSettings, IKSolver

    baxter = planner.baxter
    settings = planner.settings
    exact = {a: CollisionChecker(baxter, a) for a in ("left", "right")}
    out: list[dict[str, Any]] = []
    for si, spec in enumerate(all_specs):
        _, grid, goals = _scene(spec)
        q = {a: baxter.arm(a).home for a in ("left", "right")}
        for k, goal in enumerate(goals):
            arm = goal.arm
            checker = planner.checker(arm)
            planner.set_environment(arm, grid, None)
            if not checker.is_valid(q[arm]):
                break  # the arm cannot start here (padded grid): nor can the goals after it
            solver = IKSolver(baxter.arm(arm), checker, IKSettings(**GENEROUS_IK))
            ik = solver.solve(goal, seed=1000 + k, q_hint=q[arm])
            if ik.status != "ok" or ik.q is None:
                break  # the task cannot go on from here
            q_goal = np.array(ik.q, dtype=float)
            exact[arm].set_environment(grid)
            fk = planner._segments(arm).gripper_position
            if hits_person(exact[arm], q[arm], q_goal, fk, settings.recheck):  # hard: the segment hits
                # the person (or the chair) as given, not only the planner's padding around them
                seg = planner._segments(arm)
                a = baxter.arm(arm)
                rrt = rrt_connect(
                    a.lower, a.upper, checker.is_valid, q[arm], q_goal, OFFLINE_BUDGET_S, 7 + k,
                    settings.rrt_resolution_rad, settings.rrt_range_rad, seg.segment_free,
                )  # fmt: skip
                solved = bool(rrt.solved and seg.recheck(rrt.path).ok)
                out.append(
                    {"spec": si, "goal": k, "arm": arm, "q_start": q[arm].tolist(),
                     "q_goal": q_goal.tolist(), "solved": solved}
                )  # fmt: skip
            q[arm] = q_goal  # the engine goes on from where this goal left the arm
    return out


def hard_suite(planner: Any, quick: bool = False) -> tuple[list[Problem], str]:
    """The hard problems (see the module docstring) and how "has a solution" was decided."""
    all_specs = specs(quick)
    path = cache_dir() / f"planning_bench_hard_{_cache_key(all_specs)}.json"
    how = f"RRT-Connect {OFFLINE_BUDGET_S:g} s CPU per problem offline, dense re-checked"
    rows = None
    if path.is_file():
        try:
            rows = json.loads(path.read_text())
            how += f", cached in {path.name}"
        except (OSError, ValueError):
            rows = None
    if rows is None:
        rows = _offline(all_specs, planner)
        how += ", computed now"
        with contextlib.suppress(OSError):  # a read-only cache: the answers are not kept
            write_text_atomic(path, json.dumps(rows))
    problems = []
    scenes: dict[int, tuple[Placement, OccupancyGrid, tuple[PoseGoal, ...]]] = {}
    for i, r in enumerate(rows):
        spec = all_specs[r["spec"]]
        if r["spec"] not in scenes:
            scenes[r["spec"]] = _scene(spec)
        placement, grid, goals = scenes[r["spec"]]
        problems.append(
            Problem(
                i, spec.height_m, spec.seated, placement, grid, goals[r["goal"]],
                arm=r["arm"], q_start=np.array(r["q_start"]), q_goal=np.array(r["q_goal"]),
                known_solution=bool(r["solved"]), label=f"{spec.template}#{r['goal']}"
                + (" raised" if spec.raised else ""),
            )
        )  # fmt: skip
    return problems, how
