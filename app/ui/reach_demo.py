"""``make run`` until the web app lands: Baxter reaches the task's goals around a static person.

A loop at ``fps`` drains the panel's commands, advances a small state
machine, moves the simulated Baxter along its trajectory in real time, and
draws through :class:`~app.ui.scene.SceneView`. Plans run on one helper
thread that waits for the planner (a worker process), so the loop and the
browser stay smooth while a plan is made. Cycle: reach every goal in order,
rest, retrace the path home, rest, reach again.
"""

from __future__ import annotations

import queue
from concurrent.futures import Future, ThreadPoolExecutor
from dataclasses import dataclass, field
from typing import Protocol

import numpy as np

from app.body.capsules import skeleton_grid
from app.body.person import PersonModel, Placement
from app.clock import Clock, WallClock
from app.engine.simulated_robot import SimulatedBaxter
from app.errors import DressingError
from app.goals import PoseGoal
from app.planning.trajectory import JointTrajectory, time_arm_path
from app.planning.types import PlanRequest, PlanResult
from app.robot.model import ARMS, BaxterModel
from app.skeleton import SkeletonFrame
from app.tasks import instantiate, load_template
from app.ui import panel as cmd
from app.ui.scene import SceneView
from app.ui.trail import extend_trail, way_back
from app.vision.body_parts import body_state

PATH_SAMPLES = 60  # gripper positions drawn along a planned trajectory


class PlannerPort(Protocol):
    def plan(self, request: PlanRequest) -> PlanResult: ...


@dataclass(frozen=True)
class DemoSettings:
    """What the demo shows and how it cycles."""

    task: str = "hat"
    """Template name under models/tasks/."""
    seed: int = 0
    """Seed of IK restarts and RRT-Connect."""
    height_m: float = 1.75
    """Height of the simulated person [m]."""
    placement: Placement = field(default_factory=lambda: Placement(0.65, 0.0, 0.0))
    """Where the person starts (world)."""
    pause_s: float = 2.0
    """Rest at the goal and at home before moving on [s]."""
    replan_delay_s: float = 0.4
    """Wait after the last slider move before re-planning [s]."""
    fps: float = 20.0
    """Animation rate [1/s]."""


@dataclass
class _Motion:
    kind: str  # "reach" | "home"
    trajectories: dict[str, JointTrajectory]  # arm -> what it executes (as the robot has it)
    t0: float


class ReachDemo:
    """The demo's state machine; call :meth:`step` repeatedly (one thread only)."""

    def __init__(
        self,
        view: SceneView,
        planner: PlannerPort,
        baxter: BaxterModel,
        settings: DemoSettings | None = None,
        panel: cmd.ControlPanel | None = None,
        clock: Clock | None = None,
        commands: queue.Queue | None = None,
    ) -> None:
        self.view, self.planner, self.baxter, self.panel = view, planner, baxter, panel
        self.s = settings or DemoSettings()
        self.clock = clock or WallClock()
        self.commands: queue.Queue[cmd.Command] = commands if commands is not None else queue.Queue()
        self.template = load_template(self.s.task)
        self.person = PersonModel(self.s.height_m)
        self.robot = SimulatedBaxter(baxter)
        self.trails = {a: [baxter.arm(a).home.copy()] for a in ARMS}
        self._pool = ThreadPoolExecutor(max_workers=1, thread_name_prefix="plan")
        self._future: Future[PlanResult] | None = None
        self._motion: _Motion | None = None
        self.auto = True  # keep cycling reach -> home -> reach
        self.phase = "idle"  # idle | planning | moving | resting
        self._next: str | None = None  # what follows the current motion or rest
        self._rest_until = 0.0
        self._replan_at: float | None = None
        self._goal_index = 0
        self.message = ""
        self.last_plan: PlanResult | None = None
        self._shown_status = self._shown_text = None
        self.set_placement(self.s.placement)

    # --- the person ------------------------------------------------------------------------

    def set_placement(self, placement: Placement) -> None:
        """Move the simulated person; the goals and grid follow."""
        self.placement = placement
        joints = self.person.skeleton(placement)
        self.grid = skeleton_grid(joints)
        self.goals: tuple[PoseGoal, ...] = instantiate(self.template, body_state(SkeletonFrame(0.0, joints)))
        self.view.set_person(joints)
        self.view.set_grid(self.grid)
        self.view.set_goals(self.goals)

    # --- the loop --------------------------------------------------------------------------

    def start(self) -> None:
        """Begin the cycle with a reach (cycling stays on until Stop or Home)."""
        self._halt_then(self.clock.now(), "reach")

    def step(self) -> None:
        t = self.clock.now()
        self._drain(t)
        if self._replan_at is not None and t >= self._replan_at and self.phase in ("idle", "resting"):
            self._replan_at = None
            if self.auto:
                self._start_reach(t)
        if self.phase == "planning" and self._future is not None and self._future.done():
            self._on_plan(self._future.result(), t)
        elif self.phase == "moving" and not self.robot.is_moving(t):
            self._on_arrival(t)
        elif self.phase == "resting" and t >= self._rest_until:
            self._after_rest(t)
        self._draw(t)

    def _drain(self, t: float) -> None:
        moved: cmd.MovePerson | None = None
        while True:
            try:
                c = self.commands.get_nowait()
            except queue.Empty:
                break
            if isinstance(c, cmd.MovePerson):
                moved = c  # only the newest placement matters
            else:
                self._command(c, t)
        if moved is not None:
            self._move_person(moved, t)

    def _command(self, c: cmd.Command, t: float) -> None:
        if isinstance(c, cmd.ShowGrid):
            self.view.grid_visible = c.visible
        elif isinstance(c, cmd.Reach):
            self.auto = True
            self._goal_index = 0
            self._halt_then(t, "reach")
        elif isinstance(c, cmd.GoHome):
            self.auto = False
            self._halt_then(t, "home")
        elif isinstance(c, cmd.Stop):
            self.auto = False
            self._halt_then(t, None)
            self.message = "Stopped."

    def _move_person(self, c: cmd.MovePerson, t: float) -> None:
        try:
            self.set_placement(Placement(c.x, c.y, c.yaw))
        except DressingError as e:
            self.message = f"Cannot place the person there: {e}"
            return
        if self.phase == "planning" or (self._motion is not None and self._motion.kind == "reach"):
            self._halt_then(t, None)  # the goal moved: this plan is stale
        if self.auto:
            self._replan_at = t + self.s.replan_delay_s

    def _halt_then(self, t: float, then: str | None) -> None:
        """Stop what is going on (smoothly) and do ``then`` once at rest."""
        self._future = None  # a plan on its way is ignored
        self._next = then
        if self.phase == "moving" and self._motion is not None:
            m = self._motion
            for arm in m.trajectories:  # the robot halts the same way: keep what it will have run
                m.trajectories[arm] = m.trajectories[arm].halt(t - m.t0)
                self.robot.halt(arm, t)
            return
        self.phase = "idle"
        if then is not None:
            self._do(then, t)

    def _do(self, what: str, t: float) -> None:
        if what == "reach":
            self._start_reach(t)
        elif what == "home":
            self._start_home(t)

    # --- planning and moving ---------------------------------------------------------------

    def _start_reach(self, t: float) -> None:
        if self._goal_index >= len(self.goals):
            self._goal_index = 0
        goal = self.goals[self._goal_index]
        self.robot.settle(t)
        try:
            request = PlanRequest(goal.arm, self.robot.q(goal.arm, t), goal, self.grid, seed=self.s.seed)
        except DressingError as e:
            self._fail(f"Bad plan request: {e}")
            return
        self.phase, self._next = "planning", None
        self.message = f"Planning the reach to '{goal.name}' ..."
        self._future = self._pool.submit(self._plan, request)

    def _plan(self, request: PlanRequest) -> PlanResult:
        try:
            return self.planner.plan(request)
        except DressingError as e:  # e.g. a start outside the joint limits: shown, not raised
            return PlanResult.failure("error", str(e))

    def _on_plan(self, result: PlanResult, t: float) -> None:
        self._future, self.last_plan = None, result
        goal = self.goals[self._goal_index]
        if not result.ok or result.trajectory is None:
            self._fail(f"Cannot reach '{goal.name}': {result.status}. {result.reason}")
            return
        self.robot.execute(goal.arm, result.trajectory, t)
        self._motion = _Motion("reach", {goal.arm: result.trajectory}, t)
        self.phase = "moving"
        self._next = "reach_next"
        self.message = f"Reaching '{goal.name}' ({result.trajectory.duration:.1f} s)."
        self.view.set_path(self._gripper_path(goal.arm, result.trajectory))

    def _fail(self, message: str) -> None:
        self.phase, self.message = "idle", message
        self.view.set_path(None)

    def _start_home(self, t: float) -> None:
        self.robot.settle(t)
        trajectories = {}
        for arm in ARMS:
            back = way_back(self.trails[arm])
            if len(back) > 1:
                traj = time_arm_path(self.baxter.arm(arm), back, self.baxter.config.speed_ratio)
                self.robot.execute(arm, traj, t)
                trajectories[arm] = traj
        if not trajectories:
            self.phase, self.message = "resting", "At home."
            self._rest_until = t + self.s.pause_s
            self._next = "reach" if self.auto else None
            return
        self._motion = _Motion("home", trajectories, t)
        self.phase, self._next = "moving", "home_done"
        self.message = "Going home along the planned path."
        self.view.set_path(None)

    def _on_arrival(self, t: float) -> None:
        m = self._motion
        assert m is not None
        for arm, executed in m.trajectories.items():
            self.trails[arm] = extend_trail(self.trails[arm], executed, retrace=m.kind == "home")
        self.robot.settle(t)
        self._motion = None
        then = self._next
        self.phase = "idle"
        if then == "reach_next":
            self._goal_index += 1
            if self._goal_index < len(self.goals):
                self._start_reach(t)
                return
            self._goal_index = 0
            self._rest(t, "Done: the goal is reached.", "home" if self.auto else None)
        elif then == "home_done":
            self._rest(t, "At home.", "reach" if self.auto else None)
        elif then is not None:
            self._do(then, t)

    def _rest(self, t: float, message: str, then: str | None) -> None:
        self.phase, self.message, self._next = "resting", message, then
        self._rest_until = t + self.s.pause_s

    def _after_rest(self, t: float) -> None:
        then, self._next = self._next, None
        self.phase = "idle"
        if then is not None:
            self._do(then, t)

    def _gripper_path(self, arm: str, traj: JointTrajectory) -> np.ndarray:
        qs, _ = traj.sample_many(np.linspace(0.0, traj.duration, PATH_SAMPLES))
        model = self.baxter.arm(arm)
        return np.array([model.gripper_pose(q).position for q in qs])

    # --- drawing ---------------------------------------------------------------------------

    def screen_text(self) -> str:
        """What Baxter's screen tells the person now."""
        task = self.template.name.replace("_", " ")
        if self.phase == "planning":
            return "Please stay still for a moment."
        if self._motion is not None:
            if self._next is None:
                return "Stopping."
            return (
                f"Please stay still: I am helping you with the {task}."
                if self._motion.kind == "reach"
                else "Thank you!"
            )
        if self.phase == "resting":
            return "All done!" if self._next == "home" else "Ready when you are."
        if self.last_plan is not None and not self.last_plan.ok:
            return "I cannot reach you from here. Please wait for the operator."
        return "Stopped." if not self.auto else "Hello! Let's get you dressed."

    def _draw(self, t: float) -> None:
        self.view.set_robot({a: self.robot.q(a, t) for a in ARMS})
        text = self.screen_text()
        image = self.view.set_screen(text)
        if self.panel is not None:
            status = cmd.status_markdown(
                self.phase, self.auto, self.message, self.placement, len(self.grid), self.last_plan
            )
            if status != self._shown_status:
                self.panel.set_status(status)
                self._shown_status = status
            if text != self._shown_text:
                self.panel.set_prompt(image)
                self._shown_text = text

    def close(self) -> None:
        self._future = None
        self._pool.shutdown(wait=True, cancel_futures=True)
