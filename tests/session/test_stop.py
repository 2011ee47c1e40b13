"""Stop robot while a tick plans: the arm holds at the press, the plan that arrives after is dropped."""

from __future__ import annotations

import threading

from app.clock import SimulatedClock
from app.engine import events as ev
from app.session import commands as cmd
from app.session.runner import SessionRunner


class _HeldPlanner:
    """The real planner, each answer held until the test lets it go (a tick that plans for long)."""

    def __init__(self, planner) -> None:
        self.planner = planner
        self.planning = threading.Event()
        self.go_on = threading.Event()

    def plan(self, request):
        self.planning.set()
        assert self.go_on.wait(120.0), "the test never let the plan go"
        return self.planner.plan(request)

    def __getattr__(self, name):
        return getattr(self.planner, name)


def test_stop_robot_holds_the_arm_at_once_while_a_tick_plans_and_the_plan_never_moves_it(sim_world):
    held = _HeldPlanner(sim_world.planner)
    runner = SessionRunner(held, clock=SimulatedClock(), feasible_params=sim_world.params)
    events: list = []
    runner.put(cmd.StartEpisode(profile="tall"))
    runner.step_for(1 / 30)
    runner.episode.sinks = (*runner.episode.sinks, events.append)
    ticking = threading.Thread(target=runner.run_until_done, args=(120.0,), daemon=True)
    ticking.start()
    assert held.planning.wait(300.0), "the episode never planned"
    t_press = runner.clock.now()
    runner.put(cmd.SetMode(mode="aborted", client="client-2"))  # the browser's thread, mid-tick
    guard = runner._guard
    assert guard is not None and guard.stopped.is_set(), "the arm is held in the press, not a tick later"
    assert not runner.episode.robot.is_moving(t_press)
    n_before = len(events)
    held.go_on.set()  # the plan arrives after the press
    ticking.join(120.0)
    assert not ticking.is_alive()
    after = events[n_before:]
    kinds = [type(e).__name__ for e in after]
    assert runner.episode.outcome == "aborted", kinds
    acted = (ev.ExecutionStarted, ev.PlanAttempted, ev.GoalReached)
    assert not any(isinstance(e, acted) for e in after), kinds
    assert runner.clock.now() == t_press, "the episode ended in the tick that planned, not later"
    assert runner.state.snapshot.outcome == "aborted" and not runner.state.running
