"""The live session: episodes one after another on a background thread, as snapshots.

:class:`SessionRunner` owns everything an episode touches (the person's
side, the simulated Baxter, vision, the planner port, feasible sets, the
recorder) and runs ``episode.tick(clock.now())`` at the tracker's 30 Hz on
its own thread. Consoles never touch that state: their callbacks hand
commands to :meth:`SessionRunner.put`, applied between ticks, and they draw
:attr:`SessionRunner.state`, a frozen :class:`SessionState` published after
every tick. Its :class:`~app.snapshot.state.Snapshot` is built only by the
reducer, from the very events and frames the recorder stores, so a stored
episode reduces to what the console showed. Tests drive the same runner on a
:class:`~app.clock.SimulatedClock` with :meth:`step_for`.
"""

from __future__ import annotations

import queue
import threading
from collections.abc import Callable
from dataclasses import dataclass, field, replace
from typing import TYPE_CHECKING

from app.body.person import Placement
from app.clock import Clock, SimulatedClock, WallClock
from app.engine import events as ev
from app.engine.episode import Episode, EpisodeSettings
from app.engine.ports import ConstraintsPort, PlannerPort
from app.errors import DressingError, InvalidInputError, WrongTypeError
from app.feasible.placements import BodySize, FeasibleSetParams
from app.learning.constraints import ConstraintModel
from app.learning.selection import as_policy
from app.screen.state import ScreenState
from app.session import commands as cmd
from app.session.recorder import EpisodeRecording, Recorder, UserInfo
from app.session.sources import FrameRate, LiveSource, SourceSpec, SourceStats, TrackerSide, open_live
from app.session.stop import RobotGuard, StoppablePlanner, StopPressed
from app.session.world import World, episode_for, simulated_episode
from app.simuser.profile import load_profile
from app.simuser.user import SimulatedUser
from app.skeleton import SkeletonFrame
from app.snapshot import Snapshot, Tick, reduce
from app.tasks.loader import load_template

if TYPE_CHECKING:
    from app.hardware import Hardware, HardwareStatus
    from app.vision.camera import CameraModel

FPS = 30.0  # [Hz] the tracker's rate: one engine tick per frame
START = Placement(1.35, 0.0, 0.0)  # far from Baxter: the first episode shows a request
PREPARING = "Preparing the placements Baxter can reach..."
N_NOTICES = 20  # notices kept (each has a number: a console shows the new ones once)


@dataclass(frozen=True)
class Notice:
    """A message for every console, shown once as a notification."""

    seq: int
    level: str
    """"info", "warning" or "error"."""
    text: str


@dataclass(frozen=True)
class _Notify:
    text: str
    level: str


@dataclass(frozen=True)
class LiveSettings:
    profile: str = "tall"
    policy: str = "fewest-requests"
    task: str = "hat"
    seed: int = 0
    start: Placement = field(default_factory=lambda: START)
    fps: float = FPS
    source: SourceSpec | None = None
    """The person source at the start (None: the simulated person of ``profile``)."""


@dataclass(frozen=True)
class SessionState:
    """What every console shows: the episode's snapshot and the session around it (never mutated)."""

    snapshot: Snapshot = field(default_factory=Snapshot)
    t: float = 0.0
    """Clock time [s]."""
    running: bool = False
    """An episode is under way (not done)."""
    profile: str = ""
    policy: str = ""
    task: str = ""
    user_id: int | None = None
    status: str = ""
    """What the runner is busy with (loading, building feasible sets), or ""."""
    storage_warning: str = ""
    episode_id: int | None = None
    """Database id of the episode's record, None when not recorded."""
    controller: str = ""
    """Client id holding control ("" : nobody yet; the first to press takes it)."""
    notices: tuple[Notice, ...] = ()
    users: tuple[UserInfo, ...] = ()
    """Users in the database (real ones and the simulated persons' records)."""
    source: SourceStats = field(default_factory=SourceStats)
    source_kind: str = "simulated"
    screen_url: str = ""
    """Where the person's screen page is served ("" when it is not)."""
    hardware: HardwareStatus | None = None
    """The real robot's and ROS tracker's status, None when all is simulated."""


class SessionRunner:
    """Runs live episodes one after another; thread-safe through commands and snapshots."""

    def __init__(
        self,
        planner: PlannerPort | None = None,
        settings: LiveSettings = LiveSettings(),
        clock: Clock | None = None,
        recorder: Recorder | None = None,
        feasible_params: FeasibleSetParams | None = None,
        episode_settings: EpisodeSettings | None = None,
        world: World | None = None,
        hardware: Hardware | None = None,
        camera: CameraModel | None = None,
    ) -> None:
        self.settings = settings
        self.clock = clock or WallClock()
        self.world = world or World(feasible_params, planner=planner, on_build=self._building, camera=camera)
        self.hardware = hardware
        """app.hardware.Hardware: a real robot or ROS tracker shared by the episodes (None: simulated)."""
        self.recorder = recorder
        self.episode_settings = episode_settings or EpisodeSettings()
        load_template(settings.task)  # a bad task name fails here
        self.commands: queue.Queue[object] = queue.Queue()
        self.episode: Episode | None = None
        self.episode_id: int | None = None
        self.on_screen: Callable[[ScreenState], object] | None = None
        """Called with Baxter's screen each time it changes (the person's screen page publishes it)."""
        self.on_snapshot: Callable[[Snapshot], None] | None = None
        """Tests: called with every snapshot the reducer makes after a Tick."""
        self._recording: EpisodeRecording | None = None
        self._guard: RobotGuard | None = None
        self._finalized = False
        self._user: SimulatedUser | TrackerSide | None = None
        self._pending: list[ev.EpisodeEvent | SkeletonFrame] = []
        self._snapshot = Snapshot()
        self._models: dict[str, ConstraintsPort] = {}  # learning carries over without a database too
        self._profile, self._policy, self._task = settings.profile, settings.policy, settings.task
        self._user_id: int | None = None
        self._status = ""
        self._controller = ""
        self._notices: tuple[Notice, ...] = ()
        self._seq = 0
        self._placement = settings.start
        self._source = settings.source or SourceSpec("simulated", profile=settings.profile)
        self._live: LiveSource | None = None
        self._rate = FrameRate()
        self._users: tuple[UserInfo, ...] = () if recorder is None else recorder.users()
        self.screen_url = ""
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None
        self.ticks = 0
        """Ticks run so far (for the console benchmark)."""
        self.state = SessionState(profile=self._profile, policy=self._policy, task=self._task)

    # --- commands --------------------------------------------------------------------------

    def put(self, command: object) -> None:
        """Hand a command to the runner (safe from any thread); Stop robot acts at once."""
        if isinstance(command, cmd.SetMode) and command.mode == "aborted":
            self.stop_robot()
        self.commands.put(command)

    def stop_robot(self) -> None:
        """Hold the arm now, from the calling thread, even while a tick plans (app.session.stop).

        The episode then ends "aborted" in the runner's thread when the Stop command is applied
        (at the latest when the plan in flight returns; that plan never moves the arm).
        """
        guard = self._guard
        if guard is not None and not guard.stopped.is_set():
            guard.stop(self.clock.now())

    def put_notice(self, text: str, level: str = "error") -> None:
        """A notification from another thread (applied between ticks)."""
        self.commands.put(_Notify(text, level))

    def notify(self, text: str, level: str = "error") -> None:
        """A notification for every console (safe from the runner's thread only)."""
        self._seq += 1
        self._notices = (*self._notices, Notice(self._seq, level, text))[-N_NOTICES:]

    def _drain(self) -> None:
        while True:
            try:
                c = self.commands.get_nowait()
            except queue.Empty:
                return
            try:
                self._apply(c)
            except DressingError as e:  # e.g. a bad profile or placement: shown, never raised
                self._status = f"Cannot do that: {e}"
                self.notify(f"Cannot do that: {e}")

    def _may(self, c: cmd.Command) -> bool:
        """Episode commands count only from the client in control (the first to press takes it)."""
        if not c.client or c.client == self._controller:
            return True
        if not self._controller:
            self._controller = c.client
            return True
        return False

    def _apply(self, c: object) -> None:
        if isinstance(c, _Notify):
            self.notify(c.text, c.level)
            return
        if isinstance(c, cmd.TakeControl):
            self._controller = c.client
            return
        if isinstance(c, cmd.SetMode) and c.mode == "aborted":
            pass  # Stop robot works from every console, always
        elif isinstance(c, cmd.Command) and not self._may(c):
            self.notify("Another console has control: press Take control first.", "warning")
            return
        if isinstance(c, cmd.StartEpisode):
            self._start_episode(c)
            return
        if isinstance(c, cmd.SelectTrackedUser):
            if self.hardware is None:
                raise InvalidInputError("no ROS tracker to choose a user of (run with --tracker ros)")
            self.hardware.select_user(c.user)
            return
        if isinstance(c, cmd.CreateUser):
            self._create_user(c)
            return
        if isinstance(c, cmd.ChooseSource):
            self.choose_source(SourceSpec(c.kind, profile=c.profile, port=c.port, path=c.path))
            return
        e = self.episode
        if isinstance(c, cmd.MovePerson):
            p = Placement(c.x, c.y, c.yaw)
            if self._user is not None and p != self._placement:
                self._user.set_placement(p)
            self._placement = p
        elif e is None or e.done:
            return
        elif isinstance(c, cmd.SetMode):
            guard = self._guard
            held_at = guard.stopped_at if guard is not None and c.mode == "aborted" else None
            e.command(c.mode, held_at)  # the halt is recorded at the press, not at this tick
        elif isinstance(c, cmd.StepOnce):
            e.command("step")
            e.step_once()

    # --- episodes --------------------------------------------------------------------------

    def _create_user(self, c: cmd.CreateUser) -> None:
        if self.recorder is None:
            raise DressingError("users are kept in the database, and this session has none")
        self.recorder.create_user(c.name, c.height_m, c.seated, c.notes)
        self._users = self.recorder.users()
        self.notify(f"User {c.name.strip()!r} created.", "info")

    @property
    def source(self) -> SourceSpec:
        return self._source

    def choose_source(self, spec: SourceSpec) -> None:
        """The person source of the next episodes; a live port is opened now (a taken one raises)."""
        if spec.kind in ("udp", "websocket"):
            port = open_live(spec)
            self._close_live()
            self._live = port
            spec = SourceSpec(spec.kind, port=port.port)
        elif spec.kind == "ros":
            tracker = None if self.hardware is None else self.hardware.tracker_source
            if tracker is None:
                raise InvalidInputError(
                    "the ROS tracker opens when the app starts: run it with --tracker ros"
                )
            self._close_live()
            self._live = tracker
        else:
            self._close_live()
        self._source = spec
        self.notify(f"Person source: {spec.label} (from the next episode).", "info")

    def _close_live(self) -> None:
        """Close the live port (a ROS tracker belongs to the hardware and stays open)."""
        hw_source = None if self.hardware is None else self.hardware.tracker_source
        if self._live is not None and self._live is not hw_source:
            self._live.close()
        self._live = None

    def _building(self, busy: bool) -> None:
        self._status = PREPARING if busy else ""
        if busy:
            self._publish()

    def _start_episode(self, c: cmd.StartEpisode) -> None:
        self._end_episode("a new episode was started")
        before = (self.episode, self._source)  # the live tracker's noise floor carries over
        source = self._source
        if source.kind == "simulated" and c.profile and c.profile != source.profile:
            source = self._source = SourceSpec("simulated", profile=c.profile)
        profile = load_profile(source.profile if source.kind == "simulated" else c.profile)
        template = self.world.load_task(c.task)
        self._profile, self._policy, self._task = c.profile, c.policy, template.name
        s = self.settings
        self._status = "Starting the planner..."
        self._publish()
        warm_up = getattr(self.world.planner, "warm_up", None)
        if warm_up is not None:
            warm_up()
        if self._stop.is_set():  # the app is closing: no new episode
            return
        self.world.feasible_sets(template.name, BodySize.binned(profile.height_m, profile.seated))
        rec = self.recorder
        user_id = c.user_id
        user = next((u for u in self._users if u.id == user_id), None)
        if user_id is not None and user is None:
            raise DressingError(f"no user with id {user_id} in the database (reload the page)")
        if rec is not None and user_id is None:
            user_id = rec.user_for_profile(profile)
            self._users = rec.users()
        key = str(user_id) if user_id is not None else profile.name
        stored = None if rec is None else rec.constraints(user_id)
        constraints = stored if stored is not None else self._models.get(key, ConstraintModel())
        self._user_id = user_id
        info = {"profile": profile.name, "live": True, "source": source.label}
        simulated = source.kind == "simulated"
        self._recording = (
            None
            if rec is None
            else rec.start(user_id, template.name, c.policy, s.seed, info, simulated=simulated)
        )
        self.episode_id = None if self._recording is None else self._recording.episode_id
        self._placement = s.start
        sinks = (self._pending.append, *(self._recording.sinks if self._recording else ()))
        frame_sinks = (
            self._pending.append,
            lambda f: self._rate.add(self.clock.now()),
            *(self._recording.frame_sinks if self._recording else ()),
        )
        settings = replace(self.episode_settings, policy=as_policy(c.policy), seed=s.seed)
        tolerance = None if rec is None else rec.stillness_tolerance(user_id)
        if tolerance is not None:  # the therapist's setting for this person
            settings = replace(settings, still_m=tolerance)
        name = user.name if user is not None else profile.name
        self._rate = FrameRate()
        hw = self.hardware
        robot = None if hw is None else hw.robot_side()  # None: the simulated Baxter
        screens = () if hw is None else tuple(hw.screens())
        if simulated:
            sim = simulated_episode(
                self.world,
                profile,
                template.name,
                self.clock,
                s.start,
                constraints,
                settings,
                user_name=name,
                sinks=sinks,
                frame_sinks=frame_sinks,
                robot=robot,
                screens=screens,
            )
            self.episode, self._user = sim.episode, sim.user
        else:
            seated = None if user is None else user.seated  # the user's record: the wheelchair in the grid
            side = TrackerSide(source, self.clock, self._live, seated=seated)
            self.episode, _ = episode_for(
                self.world,
                side,
                template.name,
                constraints,
                settings,
                user_name=name,
                sinks=sinks,
                frame_sinks=frame_sinks,
                robot=robot,
                screens=screens,
            )
            self._user = side
            if before[0] is not None and before[1] == source:  # the same tracker as the last episode
                adopt = getattr(self.episode.vision, "adopt_noise_floor", None)
                if adopt is not None:
                    adopt(before[0].vision)
        e = self.episode
        self._guard = RobotGuard(e.robot)  # Stop robot acts from the pressing thread
        e.robot, e.planner = self._guard, StoppablePlanner(e.planner, self._guard.stopped)
        if c.mode != "auto":
            self.episode.command(c.mode)
        self._snapshot = Snapshot()
        self._status = ""
        self._finalized = False

    def _end_episode(self, why: str) -> None:
        """Abort a running episode (the arm halts) and close its record."""
        e = self.episode
        if e is not None and not e.done:
            e.command("aborted")
        self._reduce()
        self._finalize()

    def _finalize(self) -> None:
        e, rec = self.episode, self._recording
        if e is None or not e.done or self._finalized:
            return
        self._finalized = True
        key = str(self._user_id) if self._user_id is not None else self._profile
        self._models[key] = e.constraints
        if rec is not None and not rec.finished:
            duration = e.t - (e.t_start or e.t)
            stored = rec.finish(e.outcome or "", e.n_requests, duration, e.changes)
            if stored is not None:
                self._models[key] = stored

    # --- the loop --------------------------------------------------------------------------

    def _reduce(self) -> None:
        """Fold what the engine emitted since the last call into the snapshot, then the time."""
        e = self.episode
        if e is None or e.t_start is None:
            return
        s = self._snapshot
        items, self._pending[:] = list(self._pending), []
        for item in items:
            s = reduce(s, item)
        s = reduce(s, Tick(e.t - e.t_start))
        if self.on_screen is not None and s.screen != self._snapshot.screen:
            self.on_screen(s.screen)  # the person's screen page: within this tick
        self._snapshot = s
        if self.on_snapshot is not None:
            self.on_snapshot(s)

    def tick(self) -> None:
        """One step: apply commands, advance the episode to clock.now(), publish a snapshot."""
        self.ticks += 1
        warning = self._warning()
        self._drain()
        self._reduce()  # a Stop or Pause shows in this tick's snapshot
        e = self.episode
        if e is not None and not e.done:
            try:
                e.tick(self.clock.now())
            except StopPressed:  # pressed while this tick planned: the plan is dropped, the Stop applied now
                self._drain()
        self._reduce()
        self._finalize()  # also after an abort by command
        if self._warning() and self._warning() != warning:
            self.notify(self._warning(), "warning")
        self._publish()

    def _publish(self) -> None:
        e = self.episode
        self.state = SessionState(
            snapshot=self._snapshot,
            t=self.clock.now(),
            running=e is not None and not e.done,
            profile=self._profile,
            policy=self._policy,
            task=self._task,
            user_id=self._user_id,
            status=self._status,
            storage_warning=self._warning(),
            episode_id=self.episode_id,
            controller=self._controller,
            notices=self._notices,
            users=self._users,
            source=self._source_stats(),
            source_kind=self._source.kind,
            screen_url=self.screen_url,
            hardware=None if self.hardware is None else self.hardware.status(),
        )

    def _source_stats(self) -> SourceStats:
        e = self.episode
        fps, age = self._rate.stats(self.clock.now())
        if e is None:
            return SourceStats(self._source.label)
        rejected = tuple(sorted((k, int(v)) for k, v in e.vision.rejected.items() if v))
        live = self._live  # what a live port lost before the pipeline: a burst's oldest, oversized
        if live is not None:
            lost = (("dropped_oldest", live.dropped), ("oversized", live.oversized))
            rejected += tuple((k, int(n)) for k, n in lost if n)
        return SourceStats(self._source.label, fps, int(e.vision.accepted), rejected, age)

    def screen_state(self) -> ScreenState:
        """Baxter's screen now (the person's screen page shows it)."""
        return self.state.snapshot.screen

    def _warning(self) -> str:
        return "" if self.recorder is None else self.recorder.warning

    def step_for(self, seconds: float) -> None:
        """Tests: advance a SimulatedClock by ``seconds`` in 30 Hz ticks, ticking each time."""
        if not isinstance(self.clock, SimulatedClock):
            raise WrongTypeError("step_for needs a SimulatedClock; the WallClock runs with start()")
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
        self._thread = threading.Thread(target=self._loop, name="session-runner", daemon=True)
        self._thread.start()

    def _loop(self) -> None:
        period = 1.0 / self.settings.fps
        due = self.clock.now()
        try:
            while not self._stop.is_set():
                try:
                    self.tick()
                except Exception as e:  # noqa: BLE001 - the console must stay up and say what broke
                    self._end_failed(e)
                due = max(due + period, self.clock.now())  # never catch up on missed ticks
                self._stop.wait(max(0.0, due - self.clock.now()))
        finally:
            self._end_episode("the app was stopped")
            self._close_live()
            self._publish()

    def _end_failed(self, error: Exception) -> None:
        self.notify(f"The episode stopped on an error: {type(error).__name__}: {error}")
        try:
            self._end_episode("an error")
        except Exception:  # noqa: BLE001
            self.episode = None
        self._publish()

    def stop(self, timeout_s: float = 60.0) -> bool:
        """End the loop: a running episode is aborted and stored. False if it did not end in time."""
        self._stop.set()
        if self._thread is None:
            self._end_episode("the app was stopped")
            return True
        self._thread.join(timeout_s)
        return not self._thread.is_alive()
