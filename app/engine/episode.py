"""One dressing episode: Algorithms 1 and 2 of the paper as a state machine.

Each phase executes one line of the algorithms and names it in its events:

==================  =======  ===============================================
phase               line     what happens
==================  =======  ===============================================
WAIT_STILL          A1.3     wait until the tracked user is stopped
INSTANTIATE         A1.3     goals <- vision.instantiate(template)
PLAN                A2.3     plan <- motion.rrt(P_i); infeasible -> A2.4/5
EXECUTE             A2.6/7   arm moves while the user stays stopped
HALTED              A2.8/9   user moved: halt, wait until stopped, re-plan
SELECT              A1.6     newPose <- feasiblePosition(..., constraints)
PLAN_INTERACTIONS   A1.7     interactions <- planInteractions(newPose)
REQUEST             A1.8     show one request on Baxter's screen
AWAIT_RESPONSE      A1.8     watch the user move and stop
CHECK               A1.8     verify the expectation; learn or relax
DONE                A1.2     all goals reached, or an outcome that ends it
==================  =======  ===============================================

Turn-taking (DESIGN section 3): the arm moves only while the user is
stopped; whenever vision reports the user moving or the tracker lost, the arm
halts at once, whatever the phase. Modes: ``auto`` runs phases as far as they
can go; ``step`` runs one phase per :meth:`Episode.step_once`; ``paused``
halts the arm and holds; ``aborted`` halts and ends the episode. Time the
operator holds the episode (paused, or in step mode before the next Step)
counts neither towards its time limit nor as waiting for the person to be still.
"""

from __future__ import annotations

from collections import deque
from collections.abc import Callable, Iterable
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from app.arms import other_arm
from app.body.capsules import skeleton_grid
from app.body.occupancy import OccupancyGrid
from app.body.parts import BodyState
from app.engine import events as ev
from app.engine.body_size import KeptSize, kept_size
from app.engine.no_answer import (
    Unanswered,
    answered,
    asked_before,
    no_move_reason,
    no_move_shortfall,
    no_placement_advice,
    no_response_message,
    unanswered,
)
from app.engine.payloads import grid_payload, trajectory_payload
from app.engine.ports import (
    ConstraintsPort,
    FaultReporting,
    FeasibleSets,
    PlannerPort,
    RobotSide,
    Update,
    UserSide,
    VisionPort,
)
from app.engine.response import ResponseWatch
from app.engine.steady import steady_body
from app.engine.stillness_text import stillness_text
from app.engine.variants import PlanWait, Variants
from app.engine.vocabulary import LINES, MODES, HaltReason, Mode, Outcome, Phase
from app.errors import UnknownNameError
from app.expectation import verify_expectation
from app.feasible.placements import BodySize, FeasibleSet
from app.interaction.choice import Choice, choose_placement, task_options
from app.interaction.head_height import head_target
from app.interaction.planner import POSTURE_LAST, plan_interactions, rebase_request
from app.interaction.posture import posture_targets
from app.learning.constraints import Constraint, ConstraintChange
from app.learning.selection import Policy, Selection, SelectionSettings, select_placement
from app.planning.types import PlanRequest
from app.requests import RepositioningRequest
from app.skeleton import SkeletonFrame
from app.tasks.goals import PoseGoal
from app.tasks.template import Template, instantiate
from app.vision.stillness import PreMotion
from app.vision.watchdog import TrackerEvent

if TYPE_CHECKING:
    from app.engine.safety import SafetyMonitor


@dataclass(frozen=True)
class EpisodeSettings:
    policy: Policy = "fewest-requests"
    seed: int = 0
    initial_confidence: float = 1.0  # the paper's starting confidence
    max_rounds: int = 6  # pose selections before the episode gives up
    max_duration_s: float = 600.0  # [s] episode time limit
    response_timeout_s: float = 15.0  # [s] no movement after a request: ask again, then judge
    unanswered_rounds: int = 2  # rounds in a row of a request and its repeat with no move at all, for
    # different moves: then no_response, explained; the same move twice teaches its limit where the
    # person stands (variants.no_answer "ask-again": app/engine/no_answer.py)
    response_min_s: float = 0.4  # [s] nobody reacts to a request sooner (reading it, then moving): a
    # move seen before is not the response (the tail of the previous move, a tracker glitch)
    plan_budget_s: float = 0.5  # [s] RRT-Connect budget per goal
    planner_retries: int = 1  # a crashed or overrun planner is retried this often
    relax_margin_m: float = 0.03  # [m] beyond a bound before the user counts as having passed it
    relax_margin_rad: float = 0.06
    settle_s: float = 1.0  # [s] the user must have been stopped this long before the arm starts:
    # the paper's stop test cannot see motion slower than epsilon / gamma (a slow end of a turn)
    still_window_s: float = 0.4  # [s] and
    still_m: float = 0.025  # [m] the tighter stillness test before the arm starts: the user's stillness
    # tolerance (a therapist raises it for a person with tremor), motion beyond the tracker's noise
    still_message_s: float = 10.0  # [s] not still this long while waiting: tell the operator why
    still_timeout_s: float = 60.0  # [s] not still this long while waiting: the episode ends, explained
    lost_message_s: float = 3.0  # [s] tracker lost this long: ask the user to come back into view
    lost_timeout_s: float = 60.0  # [s] tracker lost this long: the episode ends
    robot_lost_timeout_s: float = 10.0  # [s] a transient robot fault (joint states quiet) this long: ends
    variants: Variants = Variants()  # the paper's choices beside ours (app/engine/variants.py)


class Episode:
    """Runs one template for one user; feed it time with :meth:`tick`."""

    def __init__(
        self,
        template: Template,
        user: UserSide,
        robot: RobotSide,
        planner: PlannerPort,
        vision: VisionPort,
        feasible_sets: FeasibleSets,
        constraints: ConstraintsPort,
        settings: EpisodeSettings = EpisodeSettings(),
        *,
        user_name: str = "",
        sinks: tuple[Callable[[ev.EpisodeEvent], None], ...] = (),
        frame_sinks: tuple[Callable[[SkeletonFrame], None], ...] = (),
        safety: SafetyMonitor | None = None,
    ):
        self.template = template
        self.user, self.robot, self.planner, self.vision = user, robot, planner, vision
        self.feasible_sets = feasible_sets
        self.constraints = constraints
        self.settings = settings
        self.sinks = list(sinks)
        self.frame_sinks = list(frame_sinks)
        self.rng = np.random.default_rng(settings.seed)
        self.selection = SelectionSettings(policy=settings.policy)
        self.events: list[ev.EpisodeEvent] = []
        self.changes: list[ConstraintChange] = []  # ConstraintChange records, in order, for storage
        self.phase = Phase.WAIT_STILL
        self.mode: Mode = "auto"
        self.outcome: Outcome | None = None
        self.t = 0.0
        self.t_start: float | None = None
        self.body: BodyState | None = None
        self.frame: SkeletonFrame | None = None
        self.user_stopped = False
        self.stopped_since = 0.0
        self.tracker_ok = False
        self.lost_since: float | None = None
        self.goals: tuple[PoseGoal, ...] = ()
        self.goal_index = 0
        self.grid: OccupancyGrid | None = None
        self.body_grid: OccupancyGrid | None = None  # the true body: a gripper held in the margin backs out
        self.replan = False
        self.rounds = 0
        self.requests: tuple[RepositioningRequest, ...] = ()
        self.request_index = 0
        self.n_requests = 0
        self.request_t = 0.0
        self.moved_since_request = False
        self.repeated = False
        self.planner_failures = 0
        self._plan_wait: PlanWait | None = None  # a plan the robot waits for (variants.plan_time)
        self.excluded: list[tuple[float, float, float]] = []  # placements where planning failed
        self._lost_shown = False
        self._robot_fault_since: float | None = None
        self._robot_fault_why = ""
        self._recent_parts: deque[tuple[float, np.ndarray]] = deque(maxlen=30)
        self._recent_frames: deque[SkeletonFrame] = deque(maxlen=31)  # for the body-size estimate
        self._steps_allowed = 0
        self._held_s = 0.0  # [s] episode time the operator held it (paused, or waiting for Step)
        self._user_name = user_name
        self.safety = safety  # SafetyMonitor (app.engine.safety): scales the arms' speed every tick
        self._wait_since: float | None = None  # since when the engine has waited for stillness [s]
        self._wait_told = False
        self.pre_motion: PreMotion | None = None  # the vision's last pre-motion verdict
        self._response: ResponseWatch | None = None  # the asked part's track (app/engine/response.py)
        self._asked_from: BodyState | None = None  # the body when the request was first shown
        self._no_answer = False  # the check to come judges a request the person never began to answer
        self._unanswered: list[Unanswered] = []  # unanswered moves, avoided this episode (no_answer.py)
        self._unanswered_rounds = 0  # rounds in a row with no answer at all
        self._no_answer_learned: dict[str, str] = {}  # uid -> the request's text (variants "infer")
        self._size: KeptSize | None = None  # the person's size for P, kept while the tracker agrees
        self._head_z: float | None = None  # a head height the last placement choice asks for

    # ------------------------------------------------------------------ plumbing
    def emit(self, event: ev.EpisodeEvent) -> None:
        self.events.append(event)
        for sink in self.sinks:
            sink(event)

    def _rel(self, t: float | None = None) -> float:
        """Time since the episode started [s] of the last tick, or of engine time ``t``."""
        t = self.t if t is None else t
        return t - (self.t_start if self.t_start is not None else t)

    def _line(self) -> str:
        return LINES[self.phase]

    @property
    def done(self) -> bool:
        return self.phase is Phase.DONE

    def command(self, mode: Mode, t: float | None = None) -> None:
        """Operator command, one of ``MODES`` (handed over by the UI).

        ``t``: when the arm was held for it on the engine's clock [s], if not at the last tick
        (the runner's Stop robot holds the arm in the pressing thread, between or during ticks):
        the halt, the mode change and the episode's end are recorded at that time (and pose).
        Default: the last tick's time.
        """
        if mode not in MODES:
            raise UnknownNameError("mode", mode, MODES)
        if self.done or mode == self.mode:
            return
        self.mode = mode
        at = self.t if t is None else float(t)
        self.emit(ev.ModeChanged(self._rel(at), self._line(), mode=mode))
        if mode in ("paused", "aborted") and self.robot.is_moving(at):
            self._halt("operator_pause" if mode == "paused" else "operator_stop", at)
        if mode == "aborted":
            self._finish("aborted", "stopped by the operator", at)

    def step_once(self) -> None:
        """In step mode, allow the next phase to run (when it can: a phase may wait for the person).

        One line per press: presses while a step is still pending add none, so that a phase that
        waited does not release a burst of phases after it.
        """
        self._steps_allowed = 1

    def _held(self) -> bool:
        """The operator holds the episode: paused, or in step mode with no step pending."""
        return self.mode == "paused" or (self.mode == "step" and self._steps_allowed <= 0)

    # ------------------------------------------------------------------ main loop
    def tick(self, t: float) -> None:
        """Advance to time t [s]: take the tracker's frames, keep turn-taking safe, run phases."""
        if self.t_start is not None and self._held():  # held by the operator since the last tick
            self._held_s += max(0.0, t - self.t)
        self.t = t
        if self.t_start is None:
            self.t_start = t
            self.emit(
                ev.EpisodeStarted(
                    0.0,
                    "A1.1",
                    user=self._user_name,
                    task=self.template.name,
                    policy=self.settings.policy,
                    seed=self.settings.seed,
                    constraints=[c.text for c in self.constraints.constraints],
                    known=[c.to_dict() for c in self.constraints.constraints],
                    clock_t0=t,
                    q0={a: self.robot.q(a, t).tolist() for a in ("left", "right")},
                    mode=self.mode,
                )
            )
        if self.done:
            return
        self._take_frames(t)
        if self.safety is not None:
            self.safety.tick(self, t)
        self.robot.settle(t)
        if self._check_robot():
            return
        self.user.robot_state(self.robot.is_moving(t), self.robot.gripper_positions(t))
        if self._check_lost():
            return
        if self._watch_stillness():
            return
        if self._rel() - self._held_s > self.settings.max_duration_s:  # the operator's holds do not count
            if self.robot.is_moving(t):
                self._halt("time_limit")
            self._finish("time_limit", f"no success within {self.settings.max_duration_s:.0f} s")
            return
        for _ in range(32):  # phases that need no waiting run back to back
            if self.done or self.mode in ("paused", "aborted"):
                return
            if self.mode == "step" and self._steps_allowed <= 0:
                return
            before = (self.phase, self.request_index, self.goal_index)
            progressed = self._run_phase()
            if self.phase is not before[0] and not self.done:  # the console's line highlight
                self.emit(ev.PhaseChanged(self._rel(), self._line(), phase=self.phase.value))
            if self.mode == "step" and progressed:
                self._steps_allowed -= 1
            if not progressed or before == (self.phase, self.request_index, self.goal_index):
                return

    def _take_frames(self, t: float) -> None:
        for raw in self.user.frames_until(t):
            upd = self.vision.process(raw)
            if upd.body is not None and upd.frame is not None:
                self.body, self.frame = upd.body, upd.frame
                self.tracker_ok = True  # a valid frame: tracked (a loss comes as an event)
                self._recent_frames.append(upd.frame)
                self._recent_parts.append(
                    (upd.body.t, np.array([bp.position for bp in upd.body.parts.values()]))
                )
                for sink in self.frame_sinks:
                    sink(upd.frame)
            for tr in upd.transitions:
                if tr.part == "user":
                    self._on_user_transition(tr.state == "stopped")
                elif tr.state == "moving":
                    self._on_part_moving(tr.part)
            self._tracker_events(upd.tracker_events)
        self._tracker_events(self.vision.tick(t))

    def _tracker_events(self, names: Iterable[TrackerEvent]) -> None:
        for name in names:
            if name == "tracker_lost":
                self.tracker_ok = False
                self.lost_since = self.t
                self.emit(ev.TrackerLost(self._rel(), self._line()))
                if self.robot.is_moving(self.t):
                    self._halt("tracker_lost")
            elif name == "tracker_back":
                self.tracker_ok = True
                if self.lost_since is not None and self.t - self.lost_since >= self.settings.lost_message_s:
                    self._restore_screen()
                self.lost_since = None
                self.emit(ev.TrackerBack(self._rel(), self._line()))

    def _on_user_transition(self, stopped: bool) -> None:
        self.user_stopped = stopped
        self.stopped_since = self.t
        if not stopped:
            self.emit(ev.UserMoving(self._rel(), self._line()))
            if self.robot.is_moving(self.t):
                self._halt("user_moving")  # A2.7: the robot halts at once
            return
        assert self.body is not None
        parts = {p: [*map(float, bp.position), bp.yaw] for p, bp in self.body.parts.items()}
        self.emit(ev.UserStopped(self._rel(), self._line(), parts=parts))
        self._relax_constraints()

    def _on_part_moving(self, part: str) -> None:
        """The response to a request is a move of the part it asks to move, once the user could react.

        Another part's move (an arm while asked to step back) or any move seen sooner than
        ``response_min_s`` after the request is not an answer to it: judged, it would fail (and
        the paper's inference would learn a limit where there is none). A move seen sooner that
        goes on into the real answer is not counted either: the request is then asked again.
        """
        if self.phase is not Phase.AWAIT_RESPONSE:
            return
        r = self.requests[self.request_index]
        if part in r.parts and self.t - self.request_t >= self.settings.response_min_s - 1e-9:
            self.moved_since_request = True

    def _check_robot(self) -> bool:
        """A robot reporting a fault (``fault(t)``: :class:`RobotFaultReport`) halts the arm at once.

        A transient fault (a stream gone quiet) holds the episode, as a lost tracker does, until it
        clears (the halted motion is re-planned) or lasts ``robot_lost_timeout_s``; any other
        (e-stop, disabled, master lost) ends the episode. True while phases must not run.
        """
        found = self.robot.fault(self.t) if isinstance(self.robot, FaultReporting) else None
        if found is None:
            if self._robot_fault_since is not None:
                self._robot_fault_since, self._robot_fault_why = None, ""
                self.emit(ev.RobotBack(self._rel(), self._line()))
            return False
        if self._robot_fault_since is None or found.why != self._robot_fault_why:
            self._robot_fault_since = self.t if self._robot_fault_since is None else self._robot_fault_since
            self._robot_fault_why = found.why  # a new kind of fault is told too (quiet, then e-stop)
            if self.robot.is_moving(self.t):
                self._halt(found.why)
            self.emit(ev.RobotFault(self._rel(), self._line(), **found.payload()))
        if found.transient and self.t - self._robot_fault_since < self.settings.robot_lost_timeout_s:
            return True
        self._finish("robot_fault", f"the robot stopped: {found.message}")
        return True

    def _check_lost(self) -> bool:
        """Tracker lost for long: ask the user back into view; give up after ``lost_timeout_s``."""
        if self.tracker_ok or self.lost_since is None:
            return False
        lost_for = self.t - self.lost_since
        if lost_for >= self.settings.lost_timeout_s:
            self._finish("tracker_lost", f"the tracker lost the user for {lost_for:.0f} s")
            return True
        if lost_for >= self.settings.lost_message_s and not self._lost_shown:
            self._lost_shown = True
            self._show(None, "I cannot see you. Please come back in front of me.")
        return False

    def _restore_screen(self) -> None:
        self._lost_shown = False
        if self.phase is Phase.AWAIT_RESPONSE and self.requests:
            r = self.requests[self.request_index]
            self._show(r, r.text)
        else:
            self._show(None, "Thank you. Please stay still.")

    def _show(self, request: RepositioningRequest | None, text: str, t: float | None = None) -> None:
        """Put text on Baxter's screen and say so (the person's screen page and replay follow it);
        the event at the last tick, or at engine time ``t``."""
        self.user.show(request, text)
        r = request
        of = len(self.requests) if r is not None else 0
        self.emit(
            ev.ScreenShown(
                self._rel(t),
                self._line(),
                text=text,
                action="" if r is None else r.action,
                amount=0.0 if r is None else float(r.amount),
                part="" if r is None else r.part,
                index=0 if r is None else self.request_index + 1,
                of=of,
            )
        )

    def _halt(self, why: HaltReason | str, t: float | None = None) -> None:  # str: the robot's fault kind
        t = self.t if t is None else t
        self.robot.halt_all(t)
        current = self.goals[self.goal_index] if self.goal_index < len(self.goals) else None
        goal, arm = (current.name, current.arm) if current else ("", "right")
        self.emit(
            ev.ExecutionHalted(self._rel(t), "A2.8", goal=goal, why=why, q=self.robot.q(arm, t).tolist())
        )
        if self.phase is Phase.EXECUTE:
            self.phase = Phase.HALTED

    def _finish(self, outcome: Outcome, message: str, t: float | None = None) -> None:
        """End the episode at the last tick, or at engine time ``t`` (an operator's Stop)."""
        self.outcome = outcome
        self.phase = Phase.DONE
        self._show(None, "All done, thank you!" if outcome == "success" else "Please wait for the staff.", t)
        self.emit(
            ev.EpisodeFinished(
                self._rel(t),
                "A1.2",
                outcome=outcome,
                message=message,
                requests=self.n_requests,
                duration_s=self._rel(t),
            )
        )

    def _ready(self) -> bool:
        return self.tracker_ok and self.user_stopped and self.body is not None

    def _settled(self) -> bool:
        """The condition for the arm to *start* moving: stricter than the one to go on.

        Ready, stopped for ``settle_s``, and still by a tighter test over the last
        ``still_window_s``: no body part's position moved more than ``still_m``.
        The hysteresis keeps the arm from starting just as a person begins a slow
        move that the paper's stop test (gamma, epsilon) cannot see yet.
        """
        if not (self._ready() and self.t - self.stopped_since >= self.settings.settle_s - 1e-9):
            return False
        recent = [p for t, p in self._recent_parts if t >= self.t - self.settings.still_window_s]
        s = self.settings
        self.pre_motion = self.vision.pre_motion(s.still_window_s, s.still_m)
        if self.pre_motion is not None:  # filtered parts, motion beyond the measured noise
            return self.pre_motion.still
        if len(recent) < 2:
            return False
        spread = np.ptp(np.array(recent), axis=0).max()
        return bool(spread <= self.settings.still_m)

    def _watch_stillness(self) -> bool:
        """Waiting for stillness: a word to the operator, then an explained end (settings ``still_*``)."""
        waiting = (  # for the person, not for the operator's Step
            self.phase in (Phase.WAIT_STILL, Phase.HALTED)
            and self.mode in ("auto", "step")
            and not self._held()
            and self.tracker_ok
            and not self.robot.is_moving(self.t)
        )
        if not waiting:
            self._wait_since, self._wait_told = None, False
            return False
        if self._wait_since is None:
            self._wait_since = self.t
        waited = self.t - self._wait_since
        if waited >= self.settings.still_timeout_s - 1e-9:
            self._finish("not_still", stillness_text(self, waited))
            return True
        if waited >= self.settings.still_message_s - 1e-9 and not self._wait_told:
            self._wait_told = True
            noise = self.vision.noise_m
            pm = self.pre_motion
            self.emit(
                ev.StillnessWait(
                    self._rel(),
                    self._line(),
                    waited_s=round(waited, 1),
                    noise_mm=None if noise is None else round(noise * 1000, 1),
                    tolerance_mm=round(self.settings.still_m * 1000, 1),
                    too_noisy=bool(pm is not None and pm.too_noisy),
                    text=stillness_text(self, waited),
                )
            )
        return False

    # ------------------------------------------------------------------ phases
    def _run_phase(self) -> bool:
        return _PHASE_STEPS[self.phase](self)

    def _phase_wait_still(self) -> bool:
        if not self._settled() or self.robot.is_moving(self.t):
            return False
        self.phase = Phase.INSTANTIATE
        return True

    def _phase_instantiate(self) -> bool:  # A1.3
        if not self._ready():
            self.phase = Phase.WAIT_STILL
            return True
        self._instantiate("A1.3")
        size = self._body_size()
        if self.goal_index == 0 and self._head_target(size) is not None:  # no placement, a lower head: ask it
            self.target = self._placement_now()
            self.phase = Phase.PLAN_INTERACTIONS
            return True
        if self.goal_index == 0 and not self._task_possible(size):
            return True
        self.phase = Phase.SELECT if self.goal_index == 0 and self._posture_targets(size) else Phase.PLAN
        return True

    def _task_possible(self, size: BodySize) -> bool:
        """No placement at all serves this task for this body: say so before any request."""
        if len(self.feasible_sets(self.template.name, size)):
            return True
        self.emit(
            ev.NoPlacement(
                self._rel(),
                "A1.6",
                active_constraints=[],
                advice=f"The robot cannot do the {self.template.name} task for a person of this size "
                "and posture at any placement: please ask a therapist to review the task.",
            )
        )
        self._finish("no_placement", "no placement of the feasible set serves this task")
        return False

    def _posture_targets(self, size: BodySize) -> dict[str, float]:
        """Arm heights the task wants and the tracked arms are not at (up/down requests)."""
        assert self.body is not None
        P = self.feasible_sets(self.template.name, size)
        out = posture_targets(self.template, P, self.body, size.seated)
        head = self._head_target(size)
        head = self._head_z if head is None else head  # a lowering the choice weighed and took
        return out if head is None else {**out, "head": head}

    def _head_target(self, size: BodySize) -> float | None:
        """The head height to ask for when no placement serves the task, a lower head would."""
        assert self.body is not None
        c = self.constraints.constraints
        frames = self._still_frames()
        return head_target(self.template, self.feasible_sets, frames, self.body, c, size=size)

    def _instantiate(self, line: str) -> None:
        assert self.body is not None and self.frame is not None
        frame, body = steady_body(tuple(self._recent_frames), self.stopped_since)  # app/engine/steady.py
        self.goals = instantiate(self.template, body)
        self.grid = self.user.occupancy_grid(frame)
        self.body_grid = skeleton_grid(frame.joints, self.grid.resolution, margin=0.0)  # to back out of
        self._size_stop()
        self.emit(
            ev.GoalsInstantiated(
                self._rel(),
                line,
                goals=[
                    {
                        "name": g.name,
                        "arm": g.arm,
                        "pose": g.pose.as_list(),
                        "tolerance": g.tolerance.tolist(),
                    }
                    for g in self.goals
                ],
                grid=grid_payload(self.grid),
            )
        )

    def _phase_plan(self) -> bool:  # A2.3
        if not self._ready():
            self._plan_wait = None  # a plan made before the user moved is stale
            self.phase = Phase.WAIT_STILL
            return True
        goal = self.goals[self.goal_index]
        if self._plan_wait is None:
            req = PlanRequest(
                goal.arm,
                self.robot.q(goal.arm, self.t),
                goal,
                self.grid,
                seed=int(self.rng.integers(2**31)),
                time_budget_s=self.settings.plan_budget_s,
                other_arm_q=self.robot.q(other_arm(goal.arm), self.t),  # where it really is, not home
                body_grid=self.body_grid,
            )
            self._plan_wait = PlanWait.start(self.planner.plan(req), self.t, self.settings.variants)
        if not self._plan_wait.ready(self.t):
            return False  # the robot waits for its plan (variants.plan_time)
        res, self._plan_wait = self._plan_wait.result, None
        self.emit(
            ev.PlanAttempted(
                self._rel(),
                "A2.3",
                goal=goal.name,
                status=res.status,
                reason=res.reason,
                timings_ms=dict(res.timings_ms),
                replan=self.replan,
            )
        )
        if res.status in ("error", "timeout"):
            self.planner_failures += 1
            if self.planner_failures > self.settings.planner_retries:
                self._finish("planner_error", f"the planner failed: {res.reason}")
            return True
        if not res.ok:  # A2.4-5: infeasible -> break, ask the user to reposition
            self.emit(ev.GoalInfeasible(self._rel(), "A2.4", goal=goal.name, reason=res.reason))
            self.excluded.append(self._placement_now())  # P was wrong here: do not ask for it again
            self.phase = Phase.SELECT
            return True
        assert res.trajectory is not None
        self.robot.execute(goal.arm, res.trajectory, self.t)
        if not self.replan:
            self.emit(
                ev.ExecutionStarted(
                    self._rel(),
                    "A2.6",
                    goal=goal.name,
                    arm=goal.arm,
                    duration_s=res.trajectory.duration,
                    waypoints=res.path.tolist(),
                    trajectory=trajectory_payload(res.trajectory),
                )
            )
        else:
            self.emit(
                ev.ExecutionResumed(
                    self._rel(),
                    "A2.9",
                    goal=goal.name,
                    arm=goal.arm,
                    duration_s=res.trajectory.duration,
                    trajectory=trajectory_payload(res.trajectory),
                )
            )
        self.replan = False
        self.phase = Phase.EXECUTE
        return True

    def _phase_execute(self) -> bool:  # A2.6
        if self.robot.is_moving(self.t):
            return False
        goal = self.goals[self.goal_index]
        self.emit(
            ev.GoalReached(self._rel(), "A2.6", goal=goal.name, q=self.robot.q(goal.arm, self.t).tolist())
        )
        self.goal_index += 1
        if self.goal_index >= len(self.goals):
            self._finish("success", f"{self.template.name}: every goal reached")
        else:
            self.phase = Phase.PLAN
        return True

    def _phase_halted(self) -> bool:  # A2.8-9
        if self.robot.is_moving(self.t) or not self._settled():
            return False
        self._instantiate("A2.9")
        self.replan = True
        self.phase = Phase.PLAN
        return True

    def _phase_select(self) -> bool:  # A1.6
        assert self.body is not None and self.frame is not None
        self.rounds += 1
        if self.rounds > self.settings.max_rounds:
            self._finish("round_limit", f"gave up after {self.settings.max_rounds} repositioning rounds")
            return True
        active = self.constraints.active(self.rng, self.settings.initial_confidence)
        ignored = [c for c in self.constraints.constraints if c not in active]
        size = self._body_size()
        P = self.feasible_sets(self.template.name, size)
        current = self._placement_now()
        avoid = [u.avoid for u in self._unanswered]  # tried first; asked again when nothing else is left
        sel = self._select(P, size, current, active + avoid) if avoid else None
        if sel is None or sel.placement is None:
            sel, avoid = self._select(P, size, current, active), []
        if sel.placement is None:
            self.emit(
                ev.NoPlacement(
                    self._rel(),
                    "A1.6",
                    active_constraints=[c.text for c in active],
                    advice=no_placement_advice(active, self._no_answer_learned),
                )
            )
            self._finish("no_placement", "no feasible placement satisfies the active constraints")
            return True
        self.target = sel.placement
        told, self._p_told = getattr(self, "_p_told", None), P  # P in the record once per set
        feasible = [] if P is told else np.round(P.placements[P.feasible], 3).tolist()
        self.emit(
            ev.PlacementChosen(
                self._rel(),
                "A1.6",
                placement=list(sel.placement),
                policy=self.settings.policy,
                active_constraints=[c.text for c in active],
                ignored_constraints=[c.text for c in ignored],
                candidates=sel.candidates,
                active_uids=[c.uid for c in active],
                avoided=[c.text for c in avoid],
                feasible=feasible,
            )
        )
        self.phase = Phase.PLAN_INTERACTIONS
        return True

    def _select(
        self, P: FeasibleSet, size: BodySize, current: tuple[float, float, float], active: list[Constraint]
    ) -> Selection | Choice:
        """The paper's uniform draw, or the placement whose plan asks least (app/interaction/choice.py)."""
        self._head_z = None
        if self.settings.policy != "fewest-requests":
            return select_placement(P, current, active, self.selection, self.rng, self.excluded)
        assert self.body is not None
        c = self.constraints.constraints
        opts = task_options(self.template, self.feasible_sets, size, self._still_frames(), self.body, c)
        choice = choose_placement(opts, current, active, self.selection, self.excluded, POSTURE_LAST)
        self._head_z = None if choice.option is None else choice.option.head_z
        return choice

    def _size_stop(self) -> None:
        """Size the person once per stop the engine reads (A1.3, A2.9, a check that reselects at once):
        one stop is one sample of the kept mean, however many decisions use it (app/engine/body_size.py)."""
        self._size = kept_size(self._size, self._still_frames())

    def _body_size(self) -> BodySize:
        """The size of the person at the stop the engine decides at (:meth:`_size_stop`)."""
        if self._size is None:
            self._size_stop()
        assert self._size is not None
        return self._size.size

    def _still_frames(self) -> tuple[SkeletonFrame, ...]:
        """The recent frames since the user stopped (all of them if none): a posture before a move
        (a head lowered on request) must not size the person after it."""
        recent = tuple(self._recent_frames)
        return tuple(f for f in recent if f.t >= self.stopped_since - 1e-9) or recent

    def _placement_now(self) -> tuple[float, float, float]:
        assert self.body is not None
        torso = self.body["torso"].position
        return float(torso[0]), float(torso[1]), float(self.body.user_yaw)

    def _phase_plan_interactions(self) -> bool:  # A1.7

        assert self.body is not None
        z = self._posture_targets(self._body_size())
        self.requests = plan_interactions(self.body, self.target, settings=POSTURE_LAST, z_targets=z)
        self.request_index = 0
        if not self.requests:  # already there (within tolerance) but infeasible: select again
            # (with the paper's failure handling, a pose chosen after a stop short may be where the
            # user stands: try the arm there)
            reselect = self.settings.variants.failure_handling == "reselect"
            self.phase = Phase.WAIT_STILL if reselect else Phase.SELECT
            return True
        self.phase = Phase.REQUEST
        return True

    def _phase_request(self) -> bool:  # A1.8
        if self.robot.is_moving(self.t):
            return False
        r = self.requests[self.request_index]
        if self.request_index > 0 and self.body is not None:  # expect from where the user really stopped
            r = rebase_request(r, self.body)
            self.requests = (
                *self.requests[: self.request_index],
                r,
                *self.requests[self.request_index + 1 :],
            )
        self._show(r, r.text)
        self.n_requests += 1
        self.request_t = self.t
        self.moved_since_request = False
        if not self.repeated or self._asked_from is None:  # the repeat's answer counts from the first
            self._asked_from = self.body
        noise = {p: self.vision.noise_floor_m(p) for p in r.parts}  # each asked part's own floor
        before = self._asked_from
        self._response = ResponseWatch(r, before, noise_m=noise) if before is not None else None
        self.emit(
            ev.RequestShown(
                self._rel(),
                "A1.8",
                action=r.action,
                amount=r.amount,
                part=r.part,
                text=r.text,
                index=self.request_index + 1,
                of=len(self.requests),
            )
        )
        self.phase = Phase.AWAIT_RESPONSE
        return True

    def _phase_await_response(self) -> bool:  # A1.8: the user moves, then stops
        if self._response is not None and self.body is not None:  # a move the stop test cannot see
            self._response.feed(self.t, self.body)
            if self.t - self.request_t >= self.settings.response_min_s and self._response.answered(self.t):
                self.moved_since_request = True
        begun = self._response is None or self._response.begun(self.stopped_since, self.t)  # not noise
        if self.moved_since_request and begun and self._ready():
            self.phase = Phase.CHECK
            return True
        if self.t - self.request_t < self.settings.response_timeout_s:
            return False
        if not self.repeated:  # no reaction: ask once more before judging
            self.repeated = True
            self.phase = Phase.REQUEST
            return True
        if self._ready():  # asked twice: judged; no asked part displaced since it was first shown: no answer
            assert self.body is not None
            self._no_answer = self._response is not None and not self._response.begun_by(self.body)
            self.phase = Phase.CHECK
            return True
        return False

    def _phase_check(self) -> bool:  # A1.8: verify_expectation, infer constraints
        assert self.body is not None
        r = self.requests[self.request_index]
        self.repeated = False
        result = verify_expectation(r.expectations, self.body)
        no_answer, self._no_answer = self._no_answer, False
        met = result.met and not no_answer  # never begun: not met, however near (noise within TOL)
        shortfall = {p: dict(c.shortfall) for p, c in result.parts.items() if not c.met}
        self.emit(
            ev.ExpectationChecked(
                self._rel(),
                "A1.8",
                action=r.action,
                met=met,
                shortfall=no_move_shortfall(r, self.body) if no_answer else shortfall,
                answered=not no_answer,
            )
        )
        ask_again = self.settings.variants.no_answer == "ask-again"
        twice = no_answer and ask_again and asked_before(self._unanswered, r)  # the paper's evidence
        if no_answer and ask_again and not twice:
            return self._ask_again(r)
        self._unanswered_rounds = 0
        self._unanswered = answered(self._unanswered, r)
        if met:
            self.request_index += 1
            if self.request_index < len(self.requests):
                self.phase = Phase.REQUEST
                return True
        else:
            rule = self.settings.variants.inference_rule
            if no_answer:  # learned where the person stands, on every asked part (none moved)
                why = no_move_reason(r, 2 if twice else 1)
                update = self.constraints.infer(r, None, self.body, rule="every-part", cause=why)
            else:
                update = self.constraints.infer(r, result, self.body, rule=rule)
            self._learn(update)
            if no_answer:  # a no_placement says so
                self._no_answer_learned.update((ch.after.uid, r.text) for ch in update[1])
            if twice and not update[1]:  # nothing new to learn from it: the staff can tell
                self._finish("no_response", no_response_message(r, 2, 4))
                return True
            if self.settings.variants.failure_handling == "reselect":  # the paper's: a new pose at once
                self._size_stop()  # where the person stopped, with no A1.3 before the selection
                self.phase = Phase.SELECT
                return True
        self._show(None, "Thank you. Please stay still.")
        self.phase = Phase.WAIT_STILL  # back to A1.3: re-instantiate where the user is
        return True

    def _ask_again(self, r: RepositioningRequest) -> bool:
        """No answer at all (app/engine/no_answer.py): nothing learned; select again, avoiding the move."""
        assert self._asked_from is not None
        self._unanswered.append(unanswered(r, self._asked_from, POSTURE_LAST))
        self._unanswered_rounds += 1
        if self._unanswered_rounds >= self.settings.unanswered_rounds:
            n = self._unanswered_rounds
            self._finish("no_response", no_response_message(r, n, 2 * n))
            return True
        self.phase = Phase.SELECT
        return True

    # ------------------------------------------------------------------ learning
    def _relax_constraints(self) -> None:
        if self.body is None or self.phase in (Phase.EXECUTE, Phase.HALTED):
            return
        self._learn(
            self.constraints.relax(self.body, self.settings.relax_margin_m, self.settings.relax_margin_rad)
        )

    def _learn(self, update: Update) -> None:
        model, changes = update
        self.constraints = model
        self.changes += changes
        for ch in changes:
            self.emit(
                ev.ConstraintChanged(
                    self._rel(),
                    "A1.8",
                    change=ch.kind,
                    constraint=ch.text,
                    before=ch.before_dict,
                    after=ch.after_dict,
                    reason=ch.reason,
                )
            )


_PHASE_STEPS: dict[Phase, Callable[[Episode], bool]] = {
    Phase.WAIT_STILL: Episode._phase_wait_still,
    Phase.INSTANTIATE: Episode._phase_instantiate,
    Phase.PLAN: Episode._phase_plan,
    Phase.EXECUTE: Episode._phase_execute,
    Phase.HALTED: Episode._phase_halted,
    Phase.SELECT: Episode._phase_select,
    Phase.PLAN_INTERACTIONS: Episode._phase_plan_interactions,
    Phase.REQUEST: Episode._phase_request,
    Phase.AWAIT_RESPONSE: Episode._phase_await_response,
    Phase.CHECK: Episode._phase_check,
}
"""What each phase runs (DONE runs nothing: ``tick`` returns first); True when it made progress."""
