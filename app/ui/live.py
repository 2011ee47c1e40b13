"""Live dressing episodes with the simulated user: the engine in a background thread.

:class:`EpisodeRunner` owns everything an episode touches (the simulated
user, the simulated Baxter, vision, the planner port, feasible sets,
storage) and runs ``episode.tick(clock.now())`` at the tracker's 30 Hz on
its own thread. The GUI never touches that state: its callbacks put
commands on :attr:`EpisodeRunner.commands`, applied between ticks, and the
drawing reads :attr:`EpisodeRunner.state`, a frozen snapshot published after
every tick (DESIGN section 5). Tests drive the same runner on a
:class:`~app.clock.SimulatedClock` with :meth:`step_for`.
"""

from __future__ import annotations

import queue
import threading
from collections import deque
from dataclasses import dataclass, field, replace

import numpy as np

from app.body.person import Placement
from app.clock import Clock, SimulatedClock, WallClock
from app.engine import events as ev
from app.engine.episode import LINES, Episode, EpisodeSettings
from app.engine.simulated_robot import SimulatedBaxter
from app.errors import DressingError
from app.learning.constraints import ConstraintModel
from app.learning.feasible import BodySize, FeasibleSet, FeasibleSetParams, feasible_set
from app.robot.model import ARMS, default_baxter
from app.simuser.profile import load_profile
from app.simuser.user import SimulatedUser
from app.tasks.loader import load_template
from app.ui.live_store import LiveStorage
from app.ui.live_text import describe_event
from app.ui.live_world import (
    LiveState,
    MovePerson,
    PlanTap,
    ScreenTap,
    SetMode,
    StartEpisode,
    StepOnce,
    gripper_path,
)
from app.vision.camera import load_camera
from app.vision.pipeline import VisionPipeline

FPS = 30.0  # [Hz] the tracker's rate: one engine tick per frame
START = Placement(1.35, 0.0, 0.0)  # far from Baxter: the first episode shows a request
PREPARING = "Preparing the placements Baxter can reach..."
N_EVENTS = 8  # events listed in the panel


@dataclass(frozen=True)
class LiveSettings:
    profile: str = "tall"
    policy: str = "fewest-requests"
    task: str = "hat"
    seed: int = 0
    start: Placement = field(default_factory=lambda: START)
    fps: float = FPS


class EpisodeRunner:
    """Runs live episodes one after another; thread-safe through commands and snapshots."""

    def __init__(
        self,
        planner,
        settings: LiveSettings = LiveSettings(),
        clock: Clock | None = None,
        storage: LiveStorage | None = None,
        feasible_params: FeasibleSetParams | None = None,
        episode_settings: EpisodeSettings | None = None,
    ) -> None:
        self.settings = settings
        self.clock = clock or WallClock()
        self.planner = PlanTap(planner)
        self.storage = storage
        self.feasible_params = feasible_params or FeasibleSetParams()
        self.episode_settings = episode_settings or EpisodeSettings()
        self.baxter = default_baxter()
        self.camera = load_camera()
        self.template = load_template(settings.task)
        self.commands: queue.Queue = queue.Queue()
        self.episode: Episode | None = None
        self.episode_id: int | None = None
        self._recording = None
        self._finalized = False
        self._screen: ScreenTap | None = None
        self._robot: SimulatedBaxter | None = None
        self._user: SimulatedUser | None = None
        self._sets: dict[tuple[str, BodySize], FeasibleSet] = {}
        self._models: dict[str, ConstraintModel] = {}  # learning carries over without a database too
        self._events: deque[str] = deque(maxlen=N_EVENTS)
        self._path: np.ndarray | None = None
        self._profile, self._policy = settings.profile, settings.policy
        self._status = ""
        self._placement = settings.start
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None
        self.state = LiveState(profile=self._profile, policy=self._policy, task=settings.task)

    # --- commands --------------------------------------------------------------------------

    def put(self, command: object) -> None:
        """Hand a command to the runner (safe from any thread)."""
        self.commands.put(command)

    def _drain(self) -> None:
        while True:
            try:
                c = self.commands.get_nowait()
            except queue.Empty:
                return
            try:
                self._apply(c)
            except DressingError as e:  # e.g. a placement out of range: shown, never raised
                self._status = f"Cannot do that: {e}"

    def _apply(self, c: object) -> None:
        if isinstance(c, StartEpisode):
            self._start_episode(c.profile, c.policy)
            return
        e = self.episode
        if isinstance(c, MovePerson):
            p = Placement(c.x, c.y, c.yaw)
            if self._user is not None and p != self._placement:
                self._user.set_placement(p)
            self._placement = p
        elif e is None or e.done:
            return
        elif isinstance(c, SetMode):
            e.command(c.mode)
        elif isinstance(c, StepOnce):
            e.command("step")
            e.step_once()

    # --- episodes --------------------------------------------------------------------------

    def _start_episode(self, profile_name: str, policy: str) -> None:
        self._end_episode("a new episode was started")
        profile = load_profile(profile_name)
        self._profile, self._policy = profile_name, policy
        s = self.settings
        self._status = "Starting the planner..."
        self._publish()
        warm_up = getattr(self.planner.inner, "warm_up", None)
        if warm_up is not None:
            warm_up()
        if self._stop.is_set():  # the app is closing: no new episode
            return
        self._feasible(self.template.name, BodySize.binned(profile.height_m, profile.seated))
        user_id, stored = (None, None) if self.storage is None else self.storage.user(profile)
        constraints = stored if stored is not None else self._models.get(profile_name, ConstraintModel())
        tolerance = None if self.storage is None else self.storage.stillness_tolerance(user_id)
        episode_settings = replace(self.episode_settings, policy=policy, seed=s.seed)
        if tolerance is not None:  # the therapist's setting for this person (issue 16)
            episode_settings = replace(episode_settings, still_m=tolerance)
        self._recording = None
        if self.storage is not None:
            self._recording = self.storage.start(user_id, s.task, policy, s.seed, profile_name)
        self.episode_id = None if self._recording is None else self._recording.episode_id
        self._placement = s.start
        self._user = SimulatedUser(profile, self.camera, seed=s.seed, clock=self.clock, start=s.start)
        self._screen = ScreenTap(self._user)
        self._robot = SimulatedBaxter(self.baxter)
        rec = self._recording
        self.episode = Episode(
            self.template,
            self._screen,
            self._robot,
            self.planner,
            VisionPipeline(self.camera),
            self._feasible,
            constraints,
            episode_settings,
            user_name=profile.name,
            sinks=(self._on_event, *(rec.sinks if rec else ())),
            frame_sinks=rec.frame_sinks if rec else (),
        )
        self._events.clear()
        self._path = None
        self._status = ""
        self._finalized = False

    def _end_episode(self, why: str) -> None:
        """Abort a running episode (the arm halts) and close its record."""
        e = self.episode
        if e is not None and not e.done:
            e.command("aborted")
            self._events.append(f"({why})")
        self._finalize()

    def _finalize(self) -> None:
        e, rec = self.episode, self._recording
        if e is None or not e.done or self._finalized:
            return
        self._finalized = True
        self._models[self._profile] = e.constraints
        if rec is not None and not rec.finished:
            duration = e.t - (e.t_start or e.t)
            stored = rec.finish(e.outcome or "", e.n_requests, duration, e.changes)
            if stored is not None:
                self._models[self._profile] = stored

    def _feasible(self, template: str, body: BodySize) -> FeasibleSet:
        """The engine's feasible sets: from memory, the disk cache, or built (slow, once)."""
        key = (template, body)
        if key not in self._sets:
            before, self._status = self._status, PREPARING
            self._publish()
            try:
                self._sets[key] = feasible_set(template, body, self.feasible_params, show_progress=False)
            finally:
                self._status = before
        return self._sets[key]

    def _on_event(self, event: ev.EpisodeEvent) -> None:
        self._events.append(describe_event(event))
        if isinstance(event, ev.ExecutionStarted | ev.ExecutionResumed):
            self._path = gripper_path(self.baxter, self.planner.last)
        elif isinstance(event, ev.PlanAttempted | ev.GoalReached | ev.EpisodeFinished):
            self._path = None  # a new plan replaces it; a failed one has none

    # --- the loop --------------------------------------------------------------------------

    def tick(self) -> None:
        """One step: apply commands, advance the episode to clock.now(), publish a snapshot."""
        self._drain()
        e = self.episode
        if e is not None and not e.done:
            e.tick(self.clock.now())
        self._finalize()  # also after an abort by command
        self._publish()

    def _publish(self) -> None:
        e, t = self.episode, self.clock.now()
        if e is None:
            self.state = replace(self.state, status=self._status, storage_warning=self._warning())
            return
        robot = self._robot
        assert robot is not None and self._screen is not None
        last = e.events[-1] if e.events else None
        self.state = LiveState(
            t=t,
            running=not e.done,
            profile=self._profile,
            policy=self._policy,
            task=self.settings.task,
            phase=e.phase.value,
            line=LINES[e.phase] if last is None or e.done else last.line,
            mode=e.mode,
            q={a: robot.q(a, t) for a in ARMS},
            joints=None if e.frame is None else e.frame.joints,
            frame_t=None if e.frame is None else e.frame.t,
            grid=e.grid,
            goals=e.goals,
            path=self._path,
            constraints=tuple(e.constraints.constraints),
            screen=self._screen.text,
            events=tuple(self._events),
            requests=e.n_requests,
            elapsed_s=(e.t - e.t_start) if e.t_start is not None else 0.0,
            outcome=e.outcome,
            status=self._status,
            storage_warning=self._warning(),
            episode_id=self.episode_id,
        )

    def _warning(self) -> str:
        return "" if self.storage is None else self.storage.warning

    def step_for(self, seconds: float) -> None:
        """Tests: advance a SimulatedClock by ``seconds`` in 30 Hz ticks, ticking each time."""
        if not isinstance(self.clock, SimulatedClock):
            raise TypeError("step_for needs a SimulatedClock; the WallClock runs with start()")
        for _ in range(max(1, round(seconds * self.settings.fps))):
            self.clock.advance(1.0 / self.settings.fps)
            self.tick()

    def run_until_done(self, max_seconds: float = 600.0) -> str | None:
        """Tests: tick on the SimulatedClock until the episode ends (or ``max_seconds``); the outcome."""
        for _ in range(int(max_seconds * self.settings.fps)):
            self.step_for(1.0 / self.settings.fps)
            if self.episode is not None and self.episode.done and self.commands.empty():
                break
        return None if self.episode is None else self.episode.outcome

    def start(self) -> None:
        """Run on a background thread on the (wall) clock until :meth:`stop`."""
        self._thread = threading.Thread(target=self._loop, name="episode-runner", daemon=True)
        self._thread.start()

    def _loop(self) -> None:
        period = 1.0 / self.settings.fps
        due = self.clock.now()
        try:
            while not self._stop.is_set():
                self.tick()
                due = max(due + period, self.clock.now())  # never catch up on missed ticks
                self._stop.wait(max(0.0, due - self.clock.now()))
        finally:
            self._end_episode("the app was stopped")
            self._publish()

    def stop(self, timeout_s: float = 60.0) -> bool:
        """End the loop: a running episode is aborted and stored. False if it did not end in time."""
        self._stop.set()
        if self._thread is None:
            self._end_episode("the app was stopped")
            return True
        self._thread.join(timeout_s)
        return not self._thread.is_alive()
