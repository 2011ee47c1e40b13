"""Compute budgets in the working thread's CPU time: a starved search gets the search a quiet one gets.

A thread that waits (for a core, for the GIL; here: asleep) spends no CPU time, so waiting does not
use up a budget; only the wall-clock cap (4x) ends a search that waits for that long.
"""

from __future__ import annotations

import time

import numpy as np

from app.budget import WALL_FACTOR, Budget
from app.planning.ompl_rrt import rrt_connect


def test_waiting_spends_no_cpu_budget_and_the_wall_cap_ends_it():
    b = Budget(0.05)
    time.sleep(0.1)  # twice the budget in wall-clock time, next to nothing in CPU time
    assert b.left() and b.cpu_s() < 0.05
    time.sleep(0.05 * WALL_FACTOR)
    assert b.spent() and b.hit == "wall" and "wall-clock cap" in b.describe()


def test_work_spends_the_cpu_budget():
    b = Budget(0.02, wall_factor=1000.0)  # a busy host: the work may take many times 0.02 s
    x = 0
    while b.left():
        x += 1
    assert b.hit == "cpu" and b.cpu_s() >= 0.02 and "CPU time" in b.describe()


def test_the_cpu_clock_is_read_only_once_the_wall_clock_has_passed_the_budget(monkeypatch):
    reads = [0]
    real = time.thread_time

    def counted() -> float:
        reads[0] += 1
        return real()

    monkeypatch.setattr(time, "thread_time", counted)
    b = Budget(60.0)  # a minute: not reached by the loop below
    for _ in range(1000):
        assert b.left()
    assert reads[0] == 1  # the start's
    b = Budget(0.01, wall_factor=1000.0)
    while b.left():  # CPU work: ends on the CPU budget, as without the shortcut
        pass
    assert b.hit == "cpu" and b.cpu_s() >= 0.01


def _slit(q: np.ndarray) -> bool:
    """A 2-D wall at x = 0 with a narrow slit at y in [0.3, 0.34]: RRT-Connect needs many samples."""
    return bool(abs(q[0]) > 0.02 or 0.3 < q[1] < 0.34)


def _plan(is_valid):
    lo, hi = np.array([-1.0, -1.0]), np.array([1.0, 1.0])
    return rrt_connect(lo, hi, is_valid, np.array([-0.5, -0.5]), np.array([0.5, -0.5]), 0.5, seed=3)


def test_rrt_connect_starved_mid_search_finds_the_path_a_quiet_host_finds():
    quiet = _plan(_slit)
    assert quiet.solved
    calls = [0]

    def descheduled(q):  # the process loses its cores for longer than the whole budget, once
        calls[0] += 1
        if calls[0] == 20:
            time.sleep(0.7)
        return _slit(q)

    starved = _plan(descheduled)
    assert calls[0] > 20, "the sleep came before the solution"
    assert starved.solved, f"{starved.status}: a wall-clock budget ends the search here"
    np.testing.assert_array_equal(starved.path, quiet.path)
    assert starved.elapsed_ms > 500 and starved.cpu_ms < 500 and starved.budget_hit is None


def test_ik_starved_mid_search_goes_on_to_a_solution(goal_at, monkeypatch):
    from app.robot.collision import CollisionChecker
    from app.robot.ik import IKSettings, IKSolver
    from app.robot.model import default_baxter

    checker = CollisionChecker(default_baxter(), "right")
    q = np.array([0.3, -0.6, 0.2, 1.4, 0.1, 0.9, 0.0])
    assert checker.is_valid(q)
    goal = goal_at(q)
    answers = [0]
    real = checker.is_valid

    def slow_first(qq):  # the first solution waits for a core (and collides); the search goes on
        answers[0] += 1
        if answers[0] == 1:
            time.sleep(0.08)
            return False
        return real(qq)

    monkeypatch.setattr(checker, "is_valid", slow_first)
    solver = IKSolver(default_baxter().arm("right"), checker, IKSettings(table_seeds=0, time_budget_s=0.05))
    res = solver.solve(goal, seed=1)
    assert res.ok, res.message
    assert answers[0] >= 2
