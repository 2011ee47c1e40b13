"""The reach demo's state machine, on a simulated clock with a stand-in planner and view."""

from __future__ import annotations

import threading

import numpy as np
import pytest

from app.body.person import Placement
from app.clock import SimulatedClock
from app.planning.trajectory import time_arm_path
from app.planning.types import PlanRequest, PlanResult
from app.robot.model import default_baxter
from app.ui import panel as cmd
from app.ui.reach_demo import DemoSettings, ReachDemo

STEP = 0.05  # [s] simulated time per loop step


class FakeView:
    """Records what the demo draws."""

    def __init__(self):
        self.grid_visible = True
        self.robot: dict = {}
        self.path = None
        self.screen = ""
        self.persons = 0

    def set_person(self, joints):
        self.persons += 1

    def set_grid(self, grid):
        self.grid = grid

    def set_goals(self, goals):
        self.goals = goals

    def set_path(self, positions):
        self.path = positions

    def set_robot(self, q):
        self.robot = {k: np.array(v) for k, v in q.items()}

    def set_screen(self, text):
        self.screen = text
        return np.zeros((600, 1024, 3), np.uint8)


class FakePlanner:
    """Straight joint-space moves to a fixed offset from the start; or a failure."""

    def __init__(self, fail: str | None = None):
        self.requests: list[PlanRequest] = []
        self.fail = fail
        self.lock = threading.Lock()

    def plan(self, request: PlanRequest) -> PlanResult:
        with self.lock:
            self.requests.append(request)
        if self.fail:
            return PlanResult.failure("unreachable", self.fail)
        arm = default_baxter().arm(request.arm)
        goal = arm.home + np.array([-0.3, -0.2, 0.0, -0.4, 0.0, 0.0, 0.0])
        path = np.array([request.q_start, goal])
        traj = time_arm_path(arm, path, 0.3)
        return PlanResult("ok", "", goal, path, traj, {"ik": 1.0, "total": 2.0}, "ok", "direct")


def make(planner=None, **kw):
    clock = SimulatedClock()
    view = FakeView()
    settings = DemoSettings(pause_s=0.5, replan_delay_s=0.2, placement=Placement(0.95, 0.0, 0.0), **kw)
    demo = ReachDemo(view, planner or FakePlanner(), default_baxter(), settings, clock=clock)
    return demo, view, clock


def run_until(demo, clock, done, max_s=60.0):
    """Step the loop (advancing simulated time) until ``done()``; plans are awaited, not timed."""
    t_end = clock.now() + max_s
    while not done():
        if demo._future is not None:
            demo._future.result(timeout=10)
        demo.step()
        clock.advance(STEP)
        assert clock.now() < t_end, f"stuck in phase {demo.phase!r}: {demo.message}"
    demo.step()


def home(arm="right"):
    return default_baxter().arm(arm).home


def test_cycle_reach_rest_home_and_reach_again():
    planner = FakePlanner()
    demo, view, clock = make(planner)
    demo.start()
    run_until(demo, clock, lambda: demo.phase == "moving")
    assert "stay still" in view.screen and view.path is not None and len(view.path) > 10
    run_until(demo, clock, lambda: demo.phase == "resting")
    assert "reached" in demo.message and view.screen == "All done!"
    assert not np.allclose(view.robot["right"], home())  # at the goal
    run_until(demo, clock, lambda: demo.phase == "resting" and demo.message == "At home.")
    assert np.allclose(view.robot["right"], home(), atol=1e-9)  # retraced exactly
    assert np.allclose(view.robot["left"], home("left"))  # the other arm never moved
    run_until(demo, clock, lambda: len(planner.requests) == 2 and demo.phase == "moving")
    assert planner.requests[1].goal == demo.goals[0] and planner.requests[1].grid is demo.grid
    demo.close()


def test_stop_halts_smoothly_on_the_path_and_stays():
    demo, view, clock = make()
    demo.start()
    run_until(demo, clock, lambda: demo.phase == "moving")
    clock.advance(1.0)
    demo.step()
    q_before = view.robot["right"].copy()
    demo.commands.put(cmd.Stop())
    run_until(demo, clock, lambda: demo.phase == "idle")
    q_stop = view.robot["right"].copy()
    assert not np.allclose(q_stop, q_before) and not np.allclose(q_stop, home())  # decelerated, then stopped
    for _ in range(40):
        demo.step()
        clock.advance(STEP)
    assert np.allclose(view.robot["right"], q_stop) and view.screen == "Stopped."
    demo.commands.put(cmd.GoHome())
    run_until(demo, clock, lambda: demo.message == "At home.")
    assert np.allclose(view.robot["right"], home(), atol=1e-9)
    demo.close()


def test_a_failed_plan_is_shown_not_raised_and_moving_the_person_retries():
    planner = FakePlanner(fail="no IK solution within tolerance")
    demo, view, clock = make(planner)
    demo.start()
    run_until(demo, clock, lambda: demo.phase == "idle" and planner.requests)
    assert "no IK solution" in demo.message and "cannot reach" in view.screen
    assert view.path is None
    persons = view.persons
    demo.commands.put(cmd.MovePerson(0.9, 0.1, 0.2))
    demo.commands.put(cmd.MovePerson(0.85, 0.1, 0.2))  # only the newest placement is used
    run_until(demo, clock, lambda: len(planner.requests) == 2)
    assert demo.placement == Placement(0.85, 0.1, 0.2) and view.persons == persons + 1
    assert planner.requests[1].grid is demo.grid and planner.requests[1].grid is not planner.requests[0].grid
    demo.close()


def test_moving_the_person_during_a_reach_halts_and_replans_from_rest():
    planner = FakePlanner()
    demo, view, clock = make(planner)
    demo.start()
    run_until(demo, clock, lambda: demo.phase == "moving")
    clock.advance(1.0)
    demo.commands.put(cmd.MovePerson(1.0, 0.0, 0.0))
    run_until(demo, clock, lambda: len(planner.requests) == 2)
    second = planner.requests[1]
    assert not np.allclose(second.q_start, home())  # from where the arm came to rest
    run_until(demo, clock, lambda: demo.phase == "resting")
    demo.close()


def test_planner_errors_become_messages():
    class Broken:
        def plan(self, request):
            from app.errors import InvalidInputError

            raise InvalidInputError("q_start is outside the joint limits")

    demo, view, clock = make(Broken())
    demo.start()
    run_until(demo, clock, lambda: demo.phase == "idle" and demo.last_plan is not None)
    assert "joint limits" in demo.message
    demo.close()


def test_grid_toggle_reaches_the_view():
    demo, view, clock = make()
    demo.commands.put(cmd.ShowGrid(False))
    demo.step()
    assert view.grid_visible is False
    demo.close()


def test_status_names_the_phase_the_person_and_the_plan_timings():
    r = FakePlanner().plan(
        PlanRequest("right", home(), make()[0].goals[0])  # any valid request
    )
    text = cmd.status_markdown("moving", True, "Reaching.", Placement(0.9, -0.1, 0.0), 123, r)
    assert "**moving** (cycling)" in text and "x 0.90 m" in text and "123 voxels" in text
    assert "ik 1" in text and "direct" in text


@pytest.mark.parametrize("task", ["hat", "backpack"])
def test_every_goal_of_a_template_is_reached_in_order(task):
    planner = FakePlanner()
    demo, view, clock = make(planner, task=task)
    demo.start()
    run_until(demo, clock, lambda: demo.phase == "resting", max_s=200)
    assert [r.goal for r in planner.requests] == list(demo.goals)
    demo.close()
