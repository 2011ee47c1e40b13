"""Benchmark of the IK solver on the paper's hat goal: ``python -m app.robot.bench_ik``.

Population: people 1.55-1.95 m, standing or seated (with a wheelchair),
placed in front of the robot (x 0.5-1.0 m, y +-0.3 m, yaw +-0.3 rad); the
person is the capsule grid of :func:`app.body.capsules.skeleton_grid` (5 cm
margin) and the gripper's fingers and base may touch it (they hold the hat).
A goal counts as reachable when a long search (300 restarts) finds a
collision-free solution; success rate and times are over reachable goals.
Also prints collision checks per second and the time to load a grid.
"""

from __future__ import annotations

import argparse
import json
import time

import numpy as np

from app.body.capsules import skeleton_grid
from app.body.person import PersonModel, Placement, wheelchair
from app.geometry import Pose
from app.goals import PoseGoal
from app.robot.collision import CollisionChecker, gripper_touch_links
from app.robot.ik import IKSettings, IKSolver
from app.robot.model import default_baxter
from app.skeleton import JOINT_INDEX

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


def person_grid(person: PersonModel, placement: Placement):
    boxes = wheelchair().boxes if person.seated else ()
    return skeleton_grid(person.skeleton(placement), boxes=boxes, box_frame=placement)


def hat_goal(person: PersonModel, placement: Placement) -> PoseGoal:
    head = person.skeleton(placement)[JOINT_INDEX["head"]]
    return PoseGoal("right", Pose(head + np.array([0.0, 0.0, 0.10]), HAT_QUAT), HAT_TOL, "hat")


def run(n: int, seed: int) -> dict:
    baxter = default_baxter()
    checker = CollisionChecker(baxter, "right")
    checker.set_touch_links(gripper_touch_links("right"))
    solver = IKSolver(baxter.arm("right"), checker)
    oracle = IKSolver(baxter.arm("right"), checker, IKSettings(max_restarts=300, time_budget_s=5.0))
    times, ok, iters, restarts, statuses = [], [], [], [], {}
    unreachable_ms = []
    for person, placement in hat_cases(n, seed):
        checker.set_environment(person_grid(person, placement))
        goal = hat_goal(person, placement)
        t = time.thread_time()  # CPU time: the machine may be shared
        res = solver.solve(goal, seed=0)
        dt = 1e3 * (time.thread_time() - t)
        statuses[res.status] = statuses.get(res.status, 0) + 1
        reachable = res.ok or oracle.solve(goal, seed=1).ok
        if not reachable:
            unreachable_ms.append(dt)
            continue
        times.append(dt)
        ok.append(res.ok)
        iters.append(res.iterations)
        restarts.append(res.restarts)
    t_arr = np.array(times)
    return {
        "goals": n,
        "reachable": len(times),
        "statuses": statuses,
        "success_rate": float(np.mean(ok)) if ok else float("nan"),
        "median_ms": float(np.median(t_arr)) if len(t_arr) else float("nan"),
        "p95_ms": float(np.percentile(t_arr, 95)) if len(t_arr) else float("nan"),
        "median_iterations": float(np.median(iters)) if iters else float("nan"),
        "median_restarts": float(np.median(restarts)) if restarts else float("nan"),
        "unreachable_median_ms": float(np.median(unreachable_ms)) if unreachable_ms else float("nan"),
        **collision_figures(checker),
    }


def collision_figures(checker: CollisionChecker, n: int = 5000) -> dict:
    person, placement = PersonModel(1.75), Placement(0.75, 0.0)
    grid = person_grid(person, placement)
    pts = grid.points[np.random.default_rng(0).permutation(len(grid))[:20000]]
    from app.body.occupancy import OccupancyGrid

    g20k = OccupancyGrid(pts, grid.resolution)
    t = time.thread_time()
    for _ in range(10):
        checker.set_environment(g20k)
    env_ms = 1e3 * (time.thread_time() - t) / 10
    checker.set_environment(grid)
    arm = checker.arm
    q = np.random.default_rng(1).uniform(arm.lower, arm.upper, size=(n, 7))
    t = time.thread_time()
    valid = [checker.is_valid(x) for x in q]
    rate = n / (time.thread_time() - t)
    return {"checks_per_s": rate, "valid_fraction": float(np.mean(valid)), "set_environment_20k_ms": env_ms}


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--n", type=int, default=300, help="goals (people x placements)")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--json", action="store_true")
    args = p.parse_args(argv)
    out = run(args.n, args.seed)
    print(json.dumps(out, indent=2) if args.json else "\n".join(f"{k}: {v}" for k, v in out.items()))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
