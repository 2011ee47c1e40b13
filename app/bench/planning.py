"""``python -m app bench planning [--json] [--quick] [--seed N] [--set standard|hard]``: planner benchmark.

Problems: :mod:`app.bench.planning_problems` (the hat goal for people of 1.55
to 1.95 m, standing and seated, at placements in front of Baxter, each with
its own occupancy grid; start at the right arm's home); with ``--set hard``
:mod:`app.bench.planning_hard` (sleeve and strap goals whose straight segment
from the start hits the person; both arms, starts where the previous goal
left the arm; ``success_rate`` over the problems with a solution found
offline). Problems whose start is already in collision with the person are
counted and left out.

Phases, all seeded:

1. in process, per reachable problem (grid already set; the worker of phase 2
   already loaded, so that its start-up does not share the machine with these
   timings): IK alone; RRT-Connect
   alone from home to the IK solution (the direct segment is not tried, so
   this is the tree search's own time); shortcutting of that path; a loop
   of validity checks for ``collision_checks_per_s``;
2. through a :class:`PlannerWorker`, the whole request (IK, direct segment or
   RRT-Connect, shortcutting, dense re-check, timing) timed in the caller,
   messages included: ``end_to_end`` with the grid sent ahead
   (``PlannerWorker.set_grid``, as the app does when the person stops) and
   ``end_to_end_new_grid`` with a grid the worker has not seen (its octree is
   built inside the request); ``infeasible``: the same for unreachable goals.
   ``end_to_end_cpu`` is the worker's CPU time for the requests of
   ``end_to_end`` (messages excluded): on a machine shared by many processes
   the wall-clock figures include waiting for a core, CPU time does not;
3. every returned path is re-checked here, independently, at twice the
   planner's density (0.005 rad, 5 mm) against the problem's grid as given
   (the planner checks against it padded by a voxel, see
   ``app.planning.padding``), and its trajectory sampled every 2 ms against
   the velocity and acceleration limits.
"""

from __future__ import annotations

import argparse
import resource
import time
from dataclasses import dataclass, field
from functools import partial
from typing import Any

import numpy as np

from app import jsonout
from app.bench.planning_hard import hard_suite
from app.bench.planning_problems import Problem, reachability, suite
from app.body.occupancy import OccupancyGrid
from app.errors import InvalidInputError
from app.planning.ompl_rrt import rrt_connect
from app.planning.planner import Planner, PlannerSettings
from app.planning.recheck import RecheckSettings, SegmentChecker, dense_recheck, gripper_position_fn
from app.planning.simplify import shortcut_path
from app.planning.types import TIMING_KEYS, PlanRequest, PlanResult
from app.planning.worker import PlannerWorker, default_planner
from app.robot.collision import CollisionChecker

ARM = "right"
SETS = ("standard", "hard")
VERIFY = RecheckSettings(max_step_rad=0.005, max_gripper_step_m=0.005)


@dataclass
class _Samples:
    ms: dict[str, list[float]] = field(default_factory=dict)
    count: dict[str, int] = field(default_factory=dict)

    def add(self, key: str, value: float) -> None:
        self.ms.setdefault(key, []).append(value)

    def inc(self, key: str, n: int = 1) -> None:
        self.count[key] = self.count.get(key, 0) + n


def _stats(values: list[float]) -> dict[str, float | int | None]:
    if not values:
        return {"median_ms": None, "p95_ms": None, "n": 0}
    a = np.asarray(values)
    return {
        "median_ms": round(float(np.median(a)), 3),
        "p95_ms": round(float(np.percentile(a, 95)), 3),
        "n": len(a),
    }


def _median(values: list[float]) -> float | None:
    return round(float(np.median(values)), 3) if values else None


def _rate(ok: int, n: int) -> float | None:
    return round(ok / n, 4) if n else None


def _in_process(planner: Planner, problems: list[Problem], seed: int, s: _Samples) -> None:
    settings = planner.settings
    for p in problems:
        checker = planner.checker(p.arm)
        arm = planner.baxter.arm(p.arm)
        fk = gripper_position_fn(arm)
        start = p.start(arm.home)
        planner.set_environment(p.arm, p.grid, None)
        t = time.perf_counter()
        ik = planner.ik_solver(p.arm).solve(p.goal, seed=seed + p.index, q_hint=start)
        s.add("ik", (time.perf_counter() - t) * 1e3)
        s.inc("ik_ok", ik.status == "ok")
        if ik.status != "ok" or ik.q is None:
            continue
        s.inc("plan_n")
        seg = SegmentChecker(checker.is_valid, fk, settings.recheck, checker.first_invalid)  # as the planner
        rrt = rrt_connect(
            arm.lower, arm.upper, checker.is_valid, start, ik.q, 0.5, seed + p.index,
            settings.rrt_resolution_rad, settings.rrt_range_rad, seg.segment_free,
        )  # fmt: skip
        s.add("plan", rrt.elapsed_ms)
        s.inc("plan_ok", rrt.solved)
        s.add("plan_checks", seg.checks + rrt.checks)
        if not rrt.solved:
            continue
        simple = shortcut_path(rrt.path, seg.segment_free, 0.05, seed + p.index)
        s.add("simplify", simple.elapsed_ms)
        qs = np.linspace(start, ik.q, 100)
        t = time.perf_counter()
        for q in qs:
            checker.is_valid(q)
        s.add("check_s", time.perf_counter() - t)
        s.inc("checks", len(qs))


def _verify(checker: CollisionChecker, p: Problem, res: PlanResult, s: _Samples) -> None:
    """Independent checks of a returned path and trajectory: this process's checker, unpadded grid."""
    checker.set_environment(p.grid)
    arm = checker.arm
    if not dense_recheck(res.path, checker.is_valid, gripper_position_fn(arm), VERIFY).ok:
        s.inc("returned_path_collisions")
    if not p.goal.is_satisfied_by(arm.gripper_pose(res.path[-1])):
        s.inc("goal_misses")
    traj = res.trajectory
    assert traj is not None
    dt = 0.002
    q, qd = traj.sample_many(np.arange(0.0, traj.duration + dt, dt))
    over_v = np.any(np.abs(qd) > traj.velocity_limits * (1 + 1e-6) + 1e-9)
    over_a = np.any(np.abs(np.diff(qd, axis=0)) / dt > traj.acceleration_limits * (1 + 1e-6) + 1e-6)
    if over_v or over_a or traj.velocity_limits[0] > arm.velocity_limits[0] + 1e-12:
        s.inc("trajectory_limit_violations")
    s.add("motion_s", traj.duration * 1e3)


def _request(p: Problem, planner: Planner, seed: int, grid: OccupancyGrid | None = None) -> PlanRequest:
    start = p.start(planner.baxter.arm(p.arm).home)
    return PlanRequest(p.arm, start, p.goal, grid or p.grid, seed=seed + p.index)


def _through_worker(
    w: PlannerWorker, planner: Planner, reach: list[Problem], unreach: list[Problem], seed: int, s: _Samples
) -> dict[str, Any]:
    exact = {a: CollisionChecker(planner.baxter, a) for a in ("left", "right")}  # the grid as it is
    with w:
        w.warm_up()
        if reach:  # one untimed request: first-call costs inside the worker
            w.plan(_request(reach[0], planner, seed))
        for p in reach:
            build_ms = w.set_grid(p.grid, wait=True)
            if build_ms is not None:
                s.add("environment", build_ms)
            t = time.perf_counter()
            res = w.plan(_request(p, planner, seed))
            s.add("end_to_end", (time.perf_counter() - t) * 1e3)
            s.add(f"end_to_end_{res.plan_method}", (time.perf_counter() - t) * 1e3)
            s.inc("e2e_ok", res.ok)
            s.inc(f"method_{res.plan_method}")
            s.inc("dense_recheck_failures", res.recheck_failures)
            s.add("e2e_checks", res.collision_checks)
            for k, v in res.timings_ms.items():
                s.add(f"e2e_{k}", v)
            if res.ok:
                _verify(exact[p.arm], p, res, s)
            else:
                s.inc(f"e2e_{res.status}")
            fresh = OccupancyGrid(p.grid.points.copy(), p.grid.resolution)
            t = time.perf_counter()
            w.plan(_request(p, planner, seed, fresh))
            s.add("end_to_end_new_grid", (time.perf_counter() - t) * 1e3)
        for p in unreach:
            w.set_grid(p.grid, wait=True)
            t = time.perf_counter()
            res = w.plan(_request(p, planner, seed))
            s.add("infeasible", (time.perf_counter() - t) * 1e3)
            s.inc("infeasible_answered_unreachable", res.status == "unreachable")
        return w.stats()


def run(
    quick: bool = False, seed: int = 1, padding_voxels: int | None = None, problem_set: str = "standard"
) -> dict[str, Any]:
    """Run the suite (``problem_set`` "standard" or "hard"); returns the report (module docstring)."""
    if problem_set not in SETS:
        raise InvalidInputError(f"--set must be one of {SETS}; got {problem_set!r}")
    t0 = time.perf_counter()
    settings = PlannerSettings() if padding_voxels is None else PlannerSettings(padding_voxels=padding_voxels)
    worker = PlannerWorker(partial(default_planner, settings))  # loads in its own process meanwhile
    planner = Planner(settings=settings)
    if problem_set == "hard":
        planner.warm_up()
        problems, how = hard_suite(planner, quick)
    else:
        planner.warm_up((ARM,))
        problems = suite(quick)
        ik_status, how = reachability(problems, planner, quick)
    start_ok = {}
    for p in problems:
        planner.set_environment(p.arm, p.grid, None)
        start_ok[p.index] = planner.checker(p.arm).is_valid(p.start(planner.baxter.arm(p.arm).home))
    usable = [p for p in problems if start_ok[p.index]]
    if problem_set == "hard":  # every goal reachable by construction: "has a solution" decides
        reach = [p for p in usable if p.known_solution]
        unreach = []
    else:
        reach = [p for p in usable if ik_status[p.index] == "ok"]
        unreach = [p for p in usable if ik_status[p.index] != "ok"]
    s = _Samples()
    worker.warm_up()  # its loading (seconds of CPU on the other core) must not overlap the timings
    _in_process(planner, reach, seed, s)
    worker_stats = _through_worker(worker, planner, reach, unreach, seed, s)
    c = s.count.get
    own_rss = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0
    return {
        "problems": len(usable),
        "problems_detail": {
            "total": len(problems), "reachable": len(reach), "unreachable": len(unreach),
            "start_in_collision": len(problems) - len(usable),
            "no_known_solution": len(usable) - len(reach) - len(unreach),
            "reachability": how,
        },
        "success_rate": _rate(c("e2e_ok", 0), len(reach)),  # over the problems with a solution
        "ik": {**_stats(s.ms.get("ik", [])), "success_rate": _rate(c("ik_ok", 0), len(reach))},
        "plan": {**_stats(s.ms.get("plan", [])), "success_rate": _rate(c("plan_ok", 0), c("plan_n", 0))},
        "plan_collision_checks": _median(s.ms.get("plan_checks", [])),
        "simplify": _stats(s.ms.get("simplify", [])),
        "end_to_end": {
            **_stats(s.ms.get("end_to_end", [])), "success_rate": _rate(c("e2e_ok", 0), len(reach)),
        },
        "end_to_end_breakdown": {  # medians [ms] inside the worker, and validity checks per request
            **{k: _median(s.ms.get(f"e2e_{k}", [])) for k in TIMING_KEYS if k != "environment"},
            "collision_checks": _median(s.ms.get("e2e_checks", [])),
        },
        "end_to_end_cpu": _stats(s.ms.get("e2e_total_cpu", [])),
        "end_to_end_direct": _stats(s.ms.get("end_to_end_direct", [])),
        "end_to_end_rrt_connect": _stats(s.ms.get("end_to_end_rrt_connect", [])),
        "end_to_end_new_grid": _stats(s.ms.get("end_to_end_new_grid", [])),
        "environment_build": _stats(s.ms.get("environment", [])),
        "infeasible": {
            **_stats(s.ms.get("infeasible", [])),
            "answered_unreachable_rate": _rate(c("infeasible_answered_unreachable", 0), len(unreach)),
        },
        "plan_methods": {m: c(f"method_{m}", 0) for m in ("direct", "rrt_connect", "none")},
        "collision_checks_per_s": round(c("checks", 0) / max(sum(s.ms.get("check_s", [])), 1e-9)),
        "dense_recheck_failures": c("dense_recheck_failures", 0),
        "returned_path_collisions": c("returned_path_collisions", 0),
        "goal_misses": c("goal_misses", 0),
        "trajectory_limit_violations": c("trajectory_limit_violations", 0),
        "motion_duration": _stats(s.ms.get("motion_s", [])),
        "peak_rss_mb": round(max(own_rss, worker_stats["peak_rss_mb"]), 1),
        "padding_voxels": settings.padding_voxels,
        "set": problem_set,
        "seed": seed,
        "quick": quick,
        "wall_s": round(time.perf_counter() - t0, 1),
    }  # fmt: skip


def _table(r: dict[str, Any]) -> str:
    rows = [("phase", "median ms", "p95 ms", "n", "success")]
    for key in (
        "ik",
        "plan",
        "simplify",
        "end_to_end",
        "end_to_end_cpu",
        "end_to_end_direct",
        "end_to_end_rrt_connect",
        "end_to_end_new_grid",
        "environment_build",
        "infeasible",
    ):
        v = r[key]
        ok = v.get("success_rate", v.get("answered_unreachable_rate", ""))
        rows.append((key, str(v["median_ms"]), str(v["p95_ms"]), str(v["n"]), "" if ok is None else str(ok)))
    widths = [max(len(row[i]) for row in rows) for i in range(5)]
    lines = ["  ".join(c.ljust(w) for c, w in zip(row, widths, strict=True)) for row in rows]
    d = r["problems_detail"]
    lines += [
        "",
        f"problems: {r['problems']} used of {d['total']} ({d['reachable']} reachable, {d['unreachable']} "
        f"unreachable, {d['start_in_collision']} with the start in collision)",
        f"reachability: {d['reachability']}",
        f"set: {r['set']}   success rate over the problems with a solution: {r['success_rate']}"
        f" ({d['no_known_solution']} without a known solution left out)",
        f"plan methods (end to end): {r['plan_methods']}",
        f"end to end inside the worker (medians): {r['end_to_end_breakdown']}",
        f"collision checks/s: {r['collision_checks_per_s']}   peak RSS: {r['peak_rss_mb']} MB",
        f"dense re-check failures: {r['dense_recheck_failures']}   returned paths colliding: "
        f"{r['returned_path_collisions']}   goal misses: {r['goal_misses']}   "
        f"trajectory limit violations: {r['trajectory_limit_violations']}",
        f"motion duration: median {r['motion_duration']['median_ms']} ms   wall: {r['wall_s']} s",
    ]
    return "\n".join(lines)


def main(args: argparse.Namespace) -> int:
    report = run(
        quick=bool(getattr(args, "quick", False)),
        seed=int(getattr(args, "seed", 1)),
        padding_voxels=getattr(args, "padding_voxels", None),
        problem_set=getattr(args, "set", "standard"),
    )
    print(jsonout.dumps(report) if getattr(args, "json", False) else _table(report))
    return 0
