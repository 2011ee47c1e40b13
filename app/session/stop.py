"""Stop robot at any moment: the arm holds at once, even while the episode's tick is planning.

The runner's thread can be inside a tick for up to the planning budget (the planner
answers within its 0.5 s); a Stop that waited for that tick would let a plan that
arrives after the press start the arm. So a press acts from the pressing thread:
:meth:`RobotGuard.stop` halts the robot there and then; :class:`StoppablePlanner`
raises :class:`StopPressed` out of a plan that returns after the press (and the
guard out of a trajectory handed over after it), so the tick that planned ends
without acting on the plan and without an event about it, and the runner applies
the Stop (the episode ends "aborted") in that same tick.
"""

from __future__ import annotations

import threading
from typing import Any

from app.engine.ports import PlannerPort, RobotSide
from app.errors import DressingError
from app.planning.trajectory import JointTrajectory
from app.planning.types import PlanRequest, PlanResult


class StopPressed(DressingError):
    """Stop robot was pressed while a plan was in flight: the plan is dropped."""


class RobotGuard:
    """The episode's robot side behind a lock and a Stop latch (every other call passes through)."""

    def __init__(self, robot: RobotSide) -> None:
        self._robot = robot
        self._lock = threading.RLock()
        self.stopped = threading.Event()
        """Set by :meth:`stop` (from any thread); nothing moves the arm after it."""
        self.refused = 0
        """Trajectories refused after the Stop (raised as :class:`StopPressed`, never executed)."""
        self.stopped_at: float | None = None
        """The engine clock's time [s] at which :meth:`stop` held the arm (the halt's time)."""

    def stop(self, t: float) -> None:
        """Hold both arms now (any thread); later trajectories of this episode are refused."""
        with self._lock:
            self.stopped_at = t
            self.stopped.set()
            self._robot.halt_all(t)

    def execute(self, arm: str, trajectory: JointTrajectory, t: float) -> None:
        with self._lock:
            if self.stopped.is_set():  # a plan that returned just before the press
                self.refused += 1
                raise StopPressed("Stop robot was pressed: the trajectory is refused")
            self._robot.execute(arm, trajectory, t)

    def __getattr__(self, name: str) -> Any:
        value = getattr(self._robot, name)
        if not callable(value):
            return value

        def locked(*args: Any, **kwargs: Any) -> Any:
            with self._lock:
                return value(*args, **kwargs)

        return locked


class StoppablePlanner:
    """The episode's planner port: a plan that returns after Stop robot raises :class:`StopPressed`."""

    def __init__(self, planner: PlannerPort, stopped: threading.Event) -> None:
        self._planner, self._stopped = planner, stopped

    def plan(self, request: PlanRequest) -> PlanResult:
        if self._stopped.is_set():
            raise StopPressed("Stop robot was pressed: no plan")
        result = self._planner.plan(request)
        if self._stopped.is_set():
            raise StopPressed("Stop robot was pressed while planning: the plan is dropped")
        return result

    def __getattr__(self, name: str) -> Any:
        return getattr(self._planner, name)
