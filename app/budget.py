"""Compute budgets counted in the working thread's CPU time, with a wall-clock cap.

The planner's budgets (IK, RRT-Connect, shortcutting) decide how far a search
goes before it gives up. Counted in wall-clock time they made results depend on
the host's load: on two cores shared by a dozen processes a 0.5 s RRT-Connect
budget bought a fifth of the search it buys on a quiet machine, and goals that
are feasible came back infeasible. So a :class:`Budget` counts the CPU time of
the thread that runs the search (``time.thread_time``: the Python validity
checks and OMPL's C++ alike, not the time spent waiting for a core or for the
GIL), and the same request gets the same search on a busy host as on a quiet
one. A wall-clock cap of ``WALL_FACTOR`` times the budget remains, so that a
starved search still ends in bounded time (the worker's overrun guard and the
console wait for it).
"""

from __future__ import annotations

import time

WALL_FACTOR = 4.0
"""The wall-clock cap as a multiple of the CPU budget."""


class Budget:
    """``budget_s`` [s] of this thread's CPU time, or ``wall_factor * budget_s`` of wall-clock time.

    Start it in the thread that does the work: CPU time is per thread.
    """

    def __init__(self, budget_s: float, wall_factor: float = WALL_FACTOR):
        self.budget_s = float(budget_s)
        self.wall_cap_s = float(budget_s) * wall_factor
        self.cpu0 = time.thread_time()
        self.wall0 = time.perf_counter()
        self.hit: str | None = None
        """None while the budget lasts; then "cpu" (the budget spent) or "wall" (the cap reached)."""

    def cpu_s(self) -> float:
        """CPU time this thread has spent since the start [s]."""
        return time.thread_time() - self.cpu0

    def wall_s(self) -> float:
        """Wall-clock time since the start [s]."""
        return time.perf_counter() - self.wall0

    def spent(self) -> bool:
        """Whether the budget is used up (CPU time) or the wall-clock cap is reached; sticky.

        A thread's CPU time grows no faster than wall-clock time, so while less than the budget
        has passed on the wall clock (a cheap read) the CPU clock (a system call: an IK solve
        asks after every attempt, the feasible set ~10^5 times) is not read: the same answers.
        """
        if self.hit is None:
            wall = time.perf_counter() - self.wall0
            if wall >= self.budget_s:
                if self.cpu_s() >= self.budget_s:
                    self.hit = "cpu"
                elif wall >= self.wall_cap_s:
                    self.hit = "wall"
        return self.hit is not None

    def left(self) -> bool:
        """Not :meth:`spent`."""
        return not self.spent()

    def describe(self) -> str:
        """How the budget ended, in words, for a failure's reason."""
        if self.hit == "wall":
            return f"the wall-clock cap of {self.wall_cap_s:g} s (the host is busy)"
        return f"{self.budget_s:g} s of CPU time"
