"""RRT-Connect in a 7-D joint space: the only module that imports OMPL.

OMPL's Python bindings (nanobind, OMPL 2.0) have traps (see LIBRARY_NOTES):
states read from a path dangle once the problem is cleared, and nanobind
prints "leaked" warnings at exit unless every OMPL object has been released.
So every OMPL object lives inside :func:`rrt_connect` and only numpy arrays
leave it; they form no reference cycles (measured: nothing left for the
cycle collector after a solve), so they are freed on return. A full
``gc.collect()`` per call would cost 6-9 ms in a process holding the robot
model; one runs at interpreter exit instead, before nanobind's leak check.
OMPL's log level is set to WARN once per process, so its debug and info
lines never reach the terminal.
"""

from __future__ import annotations

import atexit
import gc
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
import ompl.base as ob
import ompl.geometric as og
import ompl.util as ou

from app.budget import Budget

SegmentFree = Callable[[np.ndarray, np.ndarray], bool]

ou.setLogLevel(ou.LOG_WARN)
atexit.register(gc.collect)


@dataclass(frozen=True)
class RRTResult:
    """What RRT-Connect found, as plain numpy values."""

    solved: bool
    """An exact solution was found within the budget."""
    path: np.ndarray
    """(K, 7) joint waypoints [rad] from start to goal; (0, 7) unless solved."""
    status: str
    """OMPL's planner status, in words ("Exact solution", "Timeout", ...)."""
    elapsed_ms: float
    """Wall-clock time of ``solve`` [ms]."""
    checks: int
    """Validity checks OMPL asked for."""
    cpu_ms: float = 0.0
    """CPU time of ``solve`` in this thread [ms]: what the budget counts."""
    budget_hit: str | None = None
    """None, or how the budget ended the search: "cpu" (spent) or "wall" (the wall-clock cap)."""


def _reseed(seed: int) -> None:
    """Seed OMPL's seed generator, from which every RNG made afterwards draws its seed.

    OMPL logs an error when this happens after the first RNG was made ("changing seed now will
    not lead to deterministic sampling"), but it does reseed the generator: the planner and
    sampler made next get seeds that depend only on ``seed``. The message is silenced.
    """
    ou.setLogLevel(ou.LOG_NONE)
    try:
        ou.RNG.setSeed(int(seed) % (2**31 - 2) + 1)  # OMPL ignores seed 0
    finally:
        ou.setLogLevel(ou.LOG_WARN)


def _space_information(lower: np.ndarray, upper: np.ndarray, resolution_rad: float) -> ob.SpaceInformation:
    n = len(lower)
    space = ob.RealVectorStateSpace(n)
    bounds = ob.RealVectorBounds(n)
    for i in range(n):
        bounds.setLow(i, float(lower[i]))
        bounds.setHigh(i, float(upper[i]))
    space.setBounds(bounds)
    si = ob.SpaceInformation(space)
    # OMPL's resolution is a fraction of the space's extent (its diagonal): the default 1% steps
    # ~0.12 rad for a Baxter arm, too coarse near a person; ask for resolution_rad per step instead.
    si.setStateValidityCheckingResolution(resolution_rad / space.getMaximumExtent())
    return si


def _to_state(si: ob.SpaceInformation, q: np.ndarray) -> ob.State:
    s = si.allocState()  # owned by Python: never si.freeState it
    for i, v in enumerate(q):
        s[i] = float(v)
    return s


class _DenseMotionValidator(ob.MotionValidator):  # type: ignore[misc]  # OMPL's bindings: no types
    """OMPL motion checks answered by the caller's dense segment check (``segment_free(qa, qb)``).

    Holds no reference to the SpaceInformation (that would be a cycle through C++).
    """

    def __init__(
        self, si: ob.SpaceInformation, segment_free: Callable[[np.ndarray, np.ndarray], bool], n: int
    ):
        super().__init__(si)
        self.segment_free = segment_free
        self.n = n
        self.motions = 0

    def checkMotion(self, s1: ob.State, s2: ob.State, *last_valid: object) -> bool:  # noqa: N802 (OMPL's name)
        assert not last_valid, "RRT-Connect only asks for the two-state check"
        self.motions += 1
        qa = np.array([s1[i] for i in range(self.n)])
        qb = np.array([s2[i] for i in range(self.n)])
        return bool(self.segment_free(qa, qb))


def rrt_connect(
    lower: np.ndarray,
    upper: np.ndarray,
    is_valid: Callable[[np.ndarray], bool],
    q_start: np.ndarray,
    q_goal: np.ndarray,
    time_budget_s: float,
    seed: int,
    resolution_rad: float = 0.02,
    range_rad: float | None = None,
    segment_free: SegmentFree | None = None,
    more_goals: tuple[np.ndarray, ...] = (),
) -> RRTResult:
    """Plan from ``q_start`` to ``q_goal`` with RRT-Connect, checking states with ``is_valid``.

    Motions (tree edges) are checked by ``segment_free(qa, qb)`` when given (the planner passes
    its dense segment check, so every edge of the result already meets the re-check density);
    otherwise by OMPL at joint-space (L2) steps of ``resolution_rad`` [rad]. ``seed`` seeds OMPL's
    random numbers (reproducible for the same inputs, up to the budget cutting the search).
    ``time_budget_s`` [s] is this thread's CPU time, capped at ``app.budget.WALL_FACTOR`` times it
    in wall-clock time: OMPL's own timed condition counts wall-clock time, so on a busy host it
    cut the search short and feasible goals came back infeasible.
    ``more_goals``: other (7,) goal configurations (other IK solutions of the same pose goal); the
    goal tree is rooted at all of them at once and the path ends at whichever it connects first:
    near a person one branch is often boxed in where another is open.
    """
    _reseed(seed)
    n = len(lower)
    si = _space_information(lower, upper, resolution_rad)
    checks = [0]

    def valid(state: ob.State) -> bool:
        checks[0] += 1
        return bool(is_valid(np.array([state[i] for i in range(n)])))

    si.setStateValidityChecker(valid)
    validator = None
    if segment_free is not None:
        validator = _DenseMotionValidator(si, segment_free, n)
        si.setMotionValidator(validator)
    si.setup()
    pdef = ob.ProblemDefinition(si)
    if more_goals:  # solved backwards: RRT-Connect roots its start tree at every start state at
        # once, but adds goal states to its goal tree only as that tree grows, and a boxed-in
        # goal's tree does not grow (the path is reversed below; the algorithm is symmetric)
        for q in (q_goal, *more_goals):
            pdef.addStartState(_to_state(si, q))
        pdef.setGoalState(_to_state(si, q_start))
    else:
        pdef.setStartAndGoalStates(_to_state(si, q_start), _to_state(si, q_goal))
    planner = og.RRTConnect(si)
    if range_rad is not None:
        planner.setRange(float(range_rad))
    planner.setProblemDefinition(pdef)
    planner.setup()
    budget = Budget(time_budget_s)
    ptc = ob.PlannerTerminationCondition(budget.spent)  # evaluated in this thread, no timer thread
    status = planner.solve(ptc)
    elapsed = budget.wall_s() * 1e3
    solved = bool(pdef.hasExactSolution())
    path = np.zeros((0, n))
    if solved:  # copy now: the states dangle once the planner is cleared
        sol = pdef.getSolutionPath()
        path = np.array([[sol.getState(k)[i] for i in range(n)] for k in range(sol.getStateCount())])
        del sol
        if more_goals:
            path = path[::-1].copy()
    planner.clear()
    del planner, pdef, si, valid, validator, ptc
    return RRTResult(solved, path, str(status), elapsed, checks[0], budget.cpu_s() * 1e3, budget.hit)
