"""Benchmark of the IK solver on the paper's hat goal: ``python -m app.robot.bench_ik``.

Population: people 1.55-1.95 m, standing or seated (with a wheelchair),
placed in front of the robot (x 0.5-1.0 m, y +-0.3 m, yaw +-0.3 rad); the
person is the capsule grid of :func:`app.body.capsules.skeleton_grid` (5 cm
margin). The goal is 10 cm above the top of the head (as the planning bench;
the hat template puts it 0.21 m above the head joint, the same within 2 cm)
and nothing may touch; with ``--goal joint`` it is 10 cm above the head
joint, inside the inflated head, and the gripper's fingers and base may
touch the grid (they hold the hat). A goal counts as reachable when a long
search (300 restarts) finds a collision-free solution; success rate and
times are over reachable goals. Times are CPU time (the machine is shared)
and wall-clock; ``--repeat N`` keeps each goal's fastest of N solves. Also
prints collision checks per second (random configurations, person present)
and the time to load a 20k-voxel grid.
"""

from __future__ import annotations

import argparse
import time
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np

from app import jsonout
from app.body.capsules import skeleton_grid
from app.body.occupancy import OccupancyGrid
from app.body.person import HEAD_CENTRE, PersonModel, Placement, wheelchair
from app.geometry import Pose
from app.robot.collision import CollisionChecker, gripper_touch_links
from app.robot.ik import IKResult, IKSettings, IKSolver
from app.robot.model import default_baxter
from app.skeleton import JOINT_INDEX
from app.tasks.goals import PoseGoal

HAT_QUAT = np.array([0.0, 0.70710678, 0.0, 0.70710678])
HAT_TOL = np.array([0.02, 0.02, 0.02, 0.05, 0.05, 0.05, 0.05])


def hat_cases(n: int, seed: int) -> list[tuple[PersonModel, Placement]]:
    rng = np.random.default_rng(seed)
    out = []
    for _ in range(n):
        person = PersonModel(float(rng.uniform(1.55, 1.95)), bool(rng.random() < 0.3))
        x = rng.uniform(0.65 if person.seated else 0.5, 1.0)
        y, yaw = rng.uniform(-0.3, 0.3, size=2)
        out.append((person, Placement(float(x), float(y), float(yaw))))
    return out


def person_grid(person: PersonModel, placement: Placement) -> OccupancyGrid:
    boxes = wheelchair().boxes if person.seated else ()
    return skeleton_grid(person.skeleton(placement), boxes=boxes, box_frame=placement)


def hat_goal(person: PersonModel, placement: Placement, above: str = "crown") -> PoseGoal:
    """10 cm above the crown (models/tasks/hat.toml, the planning bench) or above the head joint."""
    head = person.skeleton(placement)[JOINT_INDEX["head"]].copy()
    if above == "crown":
        head[2] += (1.0 - HEAD_CENTRE) * person.height_m
    return PoseGoal("right", Pose(head + np.array([0.0, 0.0, 0.10]), HAT_QUAT), HAT_TOL, "hat")


def _timed_solve(solver: IKSolver, goal: PoseGoal, repeat: int) -> tuple[IKResult, float, float]:
    """Result, and the fastest of ``repeat`` runs in CPU and in wall-clock time [ms]."""
    cpu, wall = np.inf, np.inf
    for _ in range(repeat):
        t, w = time.thread_time(), time.perf_counter()
        res = solver.solve(goal, seed=0)
        cpu, wall = min(cpu, time.thread_time() - t), min(wall, time.perf_counter() - w)
    return res, 1e3 * cpu, 1e3 * wall


def run(n: int, seed: int, above: str = "crown", repeat: int = 1) -> dict[str, Any]:
    baxter = default_baxter()
    checker = CollisionChecker(baxter, "right")
    if above == "joint":  # the gripper holds the hat inside the inflated head: it may touch
        checker.set_touch_links(gripper_touch_links("right"))
    solver = IKSolver(baxter.arm("right"), checker)
    oracle = IKSolver(baxter.arm("right"), checker, IKSettings(max_restarts=300, time_budget_s=5.0))
    cpu: list[float] = []
    wall: list[float] = []
    ok: list[bool] = []
    iters: list[int] = []
    restarts: list[int] = []
    statuses: dict[str, int] = {}
    unreachable: list[float] = []
    for person, placement in hat_cases(n, seed):
        checker.set_environment(person_grid(person, placement))
        goal = hat_goal(person, placement, above)
        res, c_ms, w_ms = _timed_solve(solver, goal, repeat)
        statuses[res.status] = statuses.get(res.status, 0) + 1
        if not (res.ok or oracle.solve(goal, seed=1).ok):
            unreachable.append(c_ms)
            continue
        cpu.append(c_ms)
        wall.append(w_ms)
        ok.append(res.ok)
        iters.append(res.iterations)
        restarts.append(res.restarts)

    def stat(v: Sequence[float], f: Callable[[Sequence[float]], Any]) -> float:
        return float(f(v)) if len(v) else float("nan")

    return {
        "goal": f"10 cm above the head {above}",
        "goals": n,
        "reachable": len(cpu),
        "statuses": statuses,
        "success_rate": stat(ok, np.mean),
        "median_cpu_ms": stat(cpu, np.median),
        "p95_cpu_ms": stat(cpu, lambda v: np.percentile(v, 95)),
        "median_wall_ms": stat(wall, np.median),
        "p95_wall_ms": stat(wall, lambda v: np.percentile(v, 95)),
        "median_iterations": stat(iters, np.median),
        "mean_restarts": stat(restarts, np.mean),
        "unreachable_median_cpu_ms": stat(unreachable, np.median),
        **collision_figures(checker),
    }


def random_pose_figures(n: int, seed: int) -> dict[str, Any]:
    """TRAC-IK's protocol: poses of random self-collision-free configurations, no person.

    Tolerance 1 mm / 0.002 per quaternion component (tighter than the hat's).
    """
    baxter = default_baxter()
    checker = CollisionChecker(baxter, "right")
    arm = baxter.arm("right")
    solver = IKSolver(arm, checker)
    rng = np.random.default_rng(seed)
    tol = np.array([0.001] * 3 + [0.002] * 4)
    ok: list[bool] = []
    cpu: list[float] = []
    while len(ok) < n:
        q = rng.uniform(arm.lower, arm.upper)
        if not checker.is_valid(q):
            continue
        goal = PoseGoal("right", arm.gripper_pose(q), tol, "random")
        t = time.thread_time()
        res = solver.solve(goal, seed=0)
        cpu.append(1e3 * (time.thread_time() - t))
        ok.append(res.ok)
    return {
        "random_poses": n,
        "random_success_rate": float(np.mean(ok)),
        "random_median_cpu_ms": float(np.median(cpu)),
    }


def collision_figures(checker: CollisionChecker, n: int = 5000) -> dict[str, Any]:
    """Checks/s on random configurations with a person present; set_environment time for ~20k voxels."""
    person, placement = PersonModel(1.55), Placement(0.75, 0.0)
    grid = person_grid(person, placement)  # 20483 voxels
    env_ms = []
    for _ in range(10):
        t = time.thread_time()
        checker.set_environment(grid)
        env_ms.append(1e3 * (time.thread_time() - t))
    arm = checker.arm
    q = np.random.default_rng(1).uniform(arm.lower, arm.upper, size=(n, 7))
    t = time.thread_time()
    valid = [checker.is_valid(x) for x in q]
    rate = n / (time.thread_time() - t)
    return {
        "checks_per_s": rate,
        "valid_fraction": float(np.mean(valid)),
        "grid_voxels": len(grid),
        "set_environment_median_ms": float(np.median(env_ms)),
    }


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--n", type=int, default=300, help="goals (people x placements)")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--goal", choices=("crown", "joint"), default="crown", help="10 cm above what")
    p.add_argument("--repeat", type=int, default=1, help="solve each goal N times, keep the fastest")
    p.add_argument("--random", type=int, default=300, help="random reachable poses (0: skip)")
    p.add_argument("--json", action="store_true")
    args = p.parse_args(argv)
    out = run(args.n, args.seed, args.goal, args.repeat)
    if args.random:
        out.update(random_pose_figures(args.random, args.seed))
    print(jsonout.dumps(out, indent=2) if args.json else "\n".join(f"{k}: {v}" for k, v in out.items()))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
