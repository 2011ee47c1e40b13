"""``python -m app run``: the operator's console (live episodes) in viser.

Starts the planner worker (its own process), viser, the session runner
(its own thread, 30 Hz) and one panel per browser, then draws the runner's
snapshots at ``DRAW_HZ`` until Ctrl-C or ``--headless-seconds``. Shutdown in
order: the runner aborts and stores a running episode, then the planner and
viser stop. A browser closing never stops an episode.
"""

from __future__ import annotations

import argparse
import signal
import threading
from collections.abc import Callable
from typing import TYPE_CHECKING

import viser

from app.auth.policy import Principal
from app.clock import Clock, WallClock
from app.errors import DressingError
from app.screen import ScreenServer
from app.screen.server import DEFAULT_PORT as DEFAULT_SCREEN_PORT
from app.session.commands import StartEpisode
from app.session.recorder import Recorder
from app.session.runner import LiveSettings, SessionRunner
from app.session.sources import SourceSpec
from app.simuser.profile import available_profiles, load_profile
from app.tasks.loader import list_templates
from app.ui.gate import start_gate
from app.ui.operator.panel import OperatorPanel
from app.ui.operator.view import OperatorView
from app.ui.run import CtrlC, Session, session
from app.ui.scene import SceneView
from app.ui.scene.shared import SharedScene

if TYPE_CHECKING:
    from app.feasible.placements import FeasibleSetParams
    from app.hardware import Hardware
    from app.vision.camera import CameraModel

DRAW_HZ = 15.0  # [1/s] scene and panel updates sent to the browsers
# The first view: from the person's front left, aimed right of the scene so that the panel
# does not cover the person (who starts at x = 1.35 m and comes closer).
CAMERA_POSITION = (2.9, -2.3, 2.1)  # [m]
CAMERA_LOOK_AT = (0.75, 0.35, 0.95)  # [m]


def _draw_loop(view: OperatorView, runner: SessionRunner, seconds: float | None, ctrl_c: CtrlC) -> None:
    ctrl_c.raising = False  # running: a press sets the flag this loop looks at (app.ui.run.CtrlC)
    clock = WallClock()
    end = None if seconds is None else clock.now() + seconds
    due = clock.now()
    failed = ""
    while not ctrl_c.pressed and (end is None or clock.now() < end):
        try:
            view.draw(runner.state)
        except Exception as e:  # noqa: BLE001 - a drawing bug must not take the console down
            if repr(e) != failed:  # said once, not 15 times a second
                failed = repr(e)
                print(f"warning: drawing failed: {type(e).__name__}: {e}", flush=True)
                runner.put_notice(f"Drawing failed: {type(e).__name__}: {e}")
        due = max(due + view.period(DRAW_HZ), clock.now())
        clock.sleep_until(due if end is None else min(due, end))


def _feasible_params(args: argparse.Namespace) -> FeasibleSetParams | None:
    if not getattr(args, "coarse", False):
        return None
    from app.experiments.cli import COARSE

    return COARSE


def _hardware(args: argparse.Namespace, source: SourceSpec, clock: Clock) -> Hardware | None:
    """The real robot and ROS tracker of --robot ros / --tracker ros (None: none)."""
    robot = getattr(args, "robot", "sim")
    if robot == "sim" and source.kind != "ros":
        return None
    from app.hardware import Hardware
    from app.robot.model import default_baxter

    hw = Hardware(
        robot,
        ros_tracker=source.kind == "ros",
        baxter=default_baxter,
        clock=clock,
        ros_master_uri=getattr(args, "ros_master_uri", None),
        ros_ip=getattr(args, "ros_ip", None),
    )
    print(hw.describe(), flush=True)
    return hw


def _camera(args: argparse.Namespace) -> CameraModel | None:
    """The tracker's camera model of --camera (T_world_camera); None: the default Kinect on the head."""
    path = getattr(args, "camera", None)
    if path is None:
        return None
    from app.vision.camera import load_camera

    return load_camera(path)


def main(args: argparse.Namespace, seconds: float | None) -> int:
    profile = getattr(args, "profile", "tall")
    load_profile(profile)  # a bad profile fails here, before anything starts
    source = SourceSpec.parse(getattr(args, "source", "simulated"), profile)
    settings = LiveSettings(task=args.task, seed=args.seed, profile=source.profile)
    camera = _camera(args)  # a bad camera file fails here too
    clock = WallClock()
    hardware = _hardware(args, source, clock)  # a missing ROS or robot fails before viser starts
    # The person's screen page first: a taken port is an error before anything starts.
    screen = ScreenServer(args.host, getattr(args, "screen_port", DEFAULT_SCREEN_PORT)).start()
    print(f"Person's screen: {screen.url}", flush=True)
    with session(args.host, args.port, CAMERA_POSITION, CAMERA_LOOK_AT) as run:
        run.closers.insert(0, screen.close)  # closed last, after the runner
        if hardware is not None:
            run.closers.insert(0, hardware.close)  # closed last: after the runner held the arm
        runner, view = console(
            run,
            settings,
            getattr(args, "db", None),
            _feasible_params(args),
            clock=clock,
            hardware=hardware,
            camera=camera,
            host=args.host,
        )
        runner.screen_url = screen.url
        runner.on_screen = screen.publish
        if source.kind != "simulated":
            try:
                runner.choose_source(source)
                print(f"Person source: {runner.source.label}", flush=True)
            except DressingError as e:
                print(f"error: {e}; the simulated person is used instead", flush=True)
                runner.notify(f"{e}; the simulated person is used instead")
        runner.put(StartEpisode(profile=settings.profile, policy=settings.policy, task=settings.task))
        runner.start()  # the planner and feasible sets get ready while the meshes load
        _draw_loop(view, runner, seconds, run.ctrl_c)
    # Stopped: everything is closed and the process only exits now. A Ctrl-C held down would
    # interrupt Python's own exit (an "ignored" KeyboardInterrupt traceback, exit -2): ignored;
    # a kill (SIGTERM) ends the process at once, with nothing left to close.
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, signal.SIG_DFL)
    return 0


def console(
    run: Session,
    settings: LiveSettings,
    db: str | None,
    feasible_params: FeasibleSetParams | None = None,
    clock: Clock | None = None,
    hardware: Hardware | None = None,
    camera: CameraModel | None = None,
    host: str = "127.0.0.1",
) -> tuple[SessionRunner, OperatorView]:
    """The runner, the view and one panel per browser in a run session (-> (runner, view))."""
    recorder = Recorder(db)
    if recorder.warning:
        print(recorder.warning, flush=True)
    runner = SessionRunner(
        run.planner,
        settings,
        recorder=recorder,
        feasible_params=feasible_params,
        clock=clock,
        hardware=hardware,
        camera=camera,
    )
    if recorder.warning:
        runner.notify(recorder.warning, "warning")
    run.closers.append(lambda: _stop(runner))
    profiles, tasks = available_profiles(), list_templates()
    panels: dict[int, tuple[viser.ClientHandle, OperatorPanel]] = {}  # browsers that came before the view
    view: OperatorView | None = None
    lock = threading.Lock()

    def connect(client: viser.ClientHandle) -> None:
        state = runner.state
        panel = OperatorPanel(
            client.gui,
            f"client-{client.client_id}",
            runner.put,
            profiles,
            tasks,
            state.profile or settings.profile,
            state.policy or settings.policy,
            state.task or settings.task,
            settings.start,
            None if hardware is None else (hardware.robot_kind, "ros" if hardware.tracker_source else ""),
        )
        with lock:
            drawn = view
            if drawn is None:
                panels[client.client_id] = (client, panel)
                return
        drawn.add_client(client, panel, max((n.seq for n in state.notices), default=0))

    def disconnect(client: viser.ClientHandle) -> None:
        with lock:
            panels.pop(client.client_id, None)
            drawn = view
        if drawn is not None:
            drawn.remove_client(client.client_id)

    def page(
        client: viser.ClientHandle, principal: Callable[[], Principal | None], logout: Callable[[], None]
    ) -> ConsolePage:
        connect(client)
        return ConsolePage(client, disconnect)

    # Panels first: a browser that connects while Baxter's meshes load gets its panel at once
    # (after the login, when accounts exist: app.ui.gate). The live scene goes only to the
    # browsers the gate lets see it (app.ui.scene.shared), not to viser's shared scene.
    live = SharedScene()
    gate = start_gate(run, host, db, recorder, page, live)
    if gate.warning:
        print(gate.warning, flush=True)
    assert run.server is not None  # started by session()
    scene = SceneView(live.target())
    with lock:
        view = OperatorView(live.target(), scene, runner.world.baxter)
        for client, panel in panels.values():
            view.add_client(client, panel, 0)
        panels.clear()
    return runner, view


class ConsolePage:
    """The console as one of the gate's pages (app.ui.gate): closing it stops drawing its panel."""

    def __init__(self, client: viser.ClientHandle, disconnect: Callable[[viser.ClientHandle], None]) -> None:
        self.client, self._disconnect = client, disconnect
        client.camera.position, client.camera.look_at = CAMERA_POSITION, CAMERA_LOOK_AT  # back from a page

    def close(self) -> None:
        self._disconnect(self.client)


def _stop(runner: SessionRunner) -> None:
    if not runner.stop():
        print("warning: the episode runner did not stop in time; its episode may be unrecorded", flush=True)
