"""The planner worker process: answers, survives crashes and overruns, never hangs.

Most tests use a stand-in planner (module-level, so the spawned worker can
import it) that is fast to start and can be told to hang or fail; one test
plans for real through the default worker.
"""

from __future__ import annotations

import os
import signal
import threading
import time

import numpy as np
import pytest

from app.body.occupancy import OccupancyGrid
from app.errors import InvalidInputError
from app.geometry import Pose
from app.planning.types import PlanRequest, PlanResult
from app.planning.worker import PlannerWorker
from app.tasks.goals import PoseGoal

Q0 = np.array([0.6, -0.55, 0.0, 1.2, 0.0, 0.9, 0.0])
GOAL = PoseGoal("right", Pose(np.array([0.9, -0.2, 1.8])), np.full(7, 0.02), "hat")
HANG, RAISE, BAD_INPUT = 666, 13, 7  # seeds that make the stand-in misbehave


class StandInPlanner:
    """Answers "ok" at once, and counts the distinct grid objects it was given."""

    def __init__(self) -> None:
        self.grids: list[int] = []

    def plan(self, request: PlanRequest) -> PlanResult:
        if request.seed == HANG:
            time.sleep(60.0)
        if request.seed == RAISE:
            raise RuntimeError("stand-in planner bug")
        if request.seed == BAD_INPUT:
            raise InvalidInputError("q_start is outside the right arm's joint limits: right_e1 = 3.500")
        if request.grid is not None and id(request.grid) not in self.grids:
            self.grids.append(id(request.grid))
        return PlanResult(
            "ok", f"grids={len(self.grids)}", path=np.vstack([request.q_start, request.q_start])
        )


def stand_in() -> StandInPlanner:
    return StandInPlanner()


def failing_factory() -> StandInPlanner:
    raise RuntimeError("no robot model here")


def _req(seed: int = 0, grid: OccupancyGrid | None = None) -> PlanRequest:
    return PlanRequest("right", Q0, GOAL, grid, seed=seed, time_budget_s=0.2, simplify_budget_s=0.0)


@pytest.fixture(scope="module")
def worker():
    with PlannerWorker(factory=stand_in, margin_s=1.0) as w:
        w.warm_up()
        yield w


def test_worker_answers_in_another_process(worker):
    res = worker.plan(_req())
    assert res.ok and res.path.shape == (2, 7)
    assert worker.pid != os.getpid()


def test_requests_from_several_threads_each_get_their_answer(worker):
    results = {}

    def ask(seed):
        grid = OccupancyGrid(np.array([[1.0, 0.1 * seed, 1.0]]))
        results[seed] = worker.plan(_req(seed=100 + seed, grid=grid))

    threads = [threading.Thread(target=ask, args=(k,)) for k in range(6)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert sorted(results) == list(range(6)) and all(r.ok for r in results.values())


def test_killed_worker_mid_request_is_an_error_and_the_next_request_works(worker):
    pid = worker.pid
    killer = threading.Timer(0.5, os.kill, args=(pid, signal.SIGKILL))
    killer.start()
    res = worker.plan(_req(HANG), timeout_s=30.0)
    killer.join()
    assert res.status == "error" and "died" in res.reason and "restarted" in res.reason
    assert worker.plan(_req()).ok
    assert worker.pid != pid


def test_overrun_is_a_timeout_and_the_next_request_works(worker):
    restarts = worker.restarts
    res = worker.plan(_req(HANG), timeout_s=0.5)
    assert res.status == "timeout" and "0.50 s" in res.reason
    assert worker.restarts == restarts + 1
    assert worker.plan(_req()).ok


def test_default_timeout_is_the_budgets_wall_clock_cap_plus_the_margin(worker):
    res = worker.plan(_req(HANG))  # 0.2 s budget (CPU time), capped at 4 x 0.2 s, + 1.0 s margin
    assert res.status == "timeout" and "1.80 s" in res.reason
    assert worker.plan(_req()).ok


def test_planner_exception_is_an_error_and_the_worker_survives(worker):
    pid = worker.pid
    res = worker.plan(_req(RAISE))
    assert res.status == "error" and "stand-in planner bug" in res.reason
    assert worker.pid == pid and worker.plan(_req()).ok


def test_bad_input_is_raised_in_the_caller(worker):
    with pytest.raises(InvalidInputError, match="right_e1"):
        worker.plan(_req(BAD_INPUT))
    with pytest.raises(InvalidInputError, match="PlanRequest"):
        worker.plan("plan please")
    assert worker.plan(_req()).ok


def test_set_grid_ahead_then_plan_with_it(worker):
    g = OccupancyGrid(np.array([[1.4, 0.0, 1.0]]))
    assert worker.set_grid(g, wait=True) is not None
    assert worker.set_grid(g, wait=True) == 0.0  # unchanged: not sent again
    assert worker.plan(_req(grid=g)).ok


def test_an_unchanged_grid_is_sent_once(worker):
    a = OccupancyGrid(np.array([[1.0, 0.0, 1.0]]))
    b = OccupancyGrid(np.array([[1.2, 0.0, 1.0]]))
    first = worker.plan(_req(grid=a)).reason
    assert worker.plan(_req(grid=a)).reason == first  # same object in the worker: no new grid
    n = int(first.split("=")[1])
    assert worker.plan(_req(grid=b)).reason == f"grids={n + 1}"


def test_a_worker_that_cannot_start_reports_an_error():
    with PlannerWorker(factory=failing_factory, start_timeout_s=60.0) as w:
        res = w.plan(_req())
        assert res.status == "error" and "no robot model here" in res.reason


def test_closed_worker_reports_an_error():
    w = PlannerWorker(factory=stand_in)
    w.close()
    assert w.plan(_req()).status == "error"
    w.close()  # twice is fine


@pytest.mark.slow
def test_real_planner_through_the_worker():
    with PlannerWorker() as w:
        w.warm_up()
        stats = w.stats()
        assert stats["pid"] == w.pid and stats["peak_rss_mb"] > 50
        q_goal = Q0 + np.array([0.2, -0.2, 0.0, 0.1, 0.0, 0.1, 0.0])
        from app.robot.model import default_baxter

        goal = PoseGoal("right", default_baxter().arm("right").gripper_pose(q_goal), np.full(7, 0.01))
        res = w.plan(PlanRequest("right", Q0, goal, seed=1))
        assert res.ok and res.trajectory is not None and res.trajectory.duration > 0
        assert res.timings_ms["total"] > 0
        grid = OccupancyGrid(np.array([[1.6, 0.5, 0.5], [1.6, 0.52, 0.5]]))
        assert w.set_grid(grid, wait=True) is not None  # octree built ahead of the request
        builds = w.stats()["builds"]
        res = w.plan(PlanRequest("right", Q0, goal, grid, seed=1))
        assert res.ok and w.stats()["builds"] == builds  # nothing left to build
