"""``python -m app run``: the viser app.

By default the live view (:mod:`app.ui.live_app`): dressing episodes with the
simulated user. ``--demo reach`` runs the older reach demo
(:mod:`app.ui.reach_demo`): Baxter reaching the goals around a static person.

Both start viser on ``--host``/``--port`` (0: any free port; a taken port makes
viser bind the next one, so the URL printed is the real one), the planner
worker, the scene and the panel, then run until Ctrl-C (or for
``--headless-seconds``) and shut everything down in order.
"""

from __future__ import annotations

import argparse
import contextlib
import queue
import signal
import sys
import time
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field

import numpy as np

from app.body.person import Placement
from app.clock import WallClock
from app.errors import PlanningError
from app.planning.worker import PlannerWorker
from app.robot.model import default_baxter
from app.tasks import load_template
from app.ui.panel import ControlPanel
from app.ui.reach_demo import DemoSettings, ReachDemo
from app.ui.scene import SceneView

CAMERA_POSITION = (2.4, -2.0, 1.9)  # [m] the operator's first view: from the person's front left
CAMERA_LOOK_AT = (0.35, 0.0, 1.1)
# Where the simulated person (1.75 m) starts. The hat goal was planned from the tucked home of
# models/robot/baxter.toml for x = 0.7 .. 1.0 m; at 0.65 m every IK solution above the head collided.
START_PLACEMENT = Placement(0.75, 0.0, 0.0)


def start_server(host: str, port: int, camera_position=CAMERA_POSITION, look_at=CAMERA_LOOK_AT):
    """A viser server (-> viser.ViserServer) with the panel's label and the first camera view."""
    import viser

    server = viser.ViserServer(host=host, port=port, verbose=False)
    server.gui.set_panel_label("Dressing assistant")
    server.initial_camera.position = camera_position
    server.initial_camera.look_at = look_at
    return server


def start_planner() -> PlannerWorker:
    """The worker process, started with SIGINT ignored so that Ctrl-C reaches only this process."""
    previous = signal.signal(signal.SIGINT, signal.SIG_IGN)
    try:
        return PlannerWorker()
    finally:
        signal.signal(signal.SIGINT, previous)


def _warm_up(planner: PlannerWorker, panel: ControlPanel) -> None:
    """Wait for the worker here, not in the first plan: a plan waiting for it would delay shutdown."""
    try:
        planner.warm_up()
    except PlanningError as e:  # shown; every plan will then report it too
        panel.set_status(f"The planner is not available: {e}")


class CtrlC:
    """SIGINT handler that also remembers: some loaders (meshes) swallow KeyboardInterrupt."""

    def __init__(self) -> None:
        self.pressed = False

    def __call__(self, signum: int, frame: object) -> None:
        self.pressed = True
        raise KeyboardInterrupt


@dataclass
class Session:
    """What an app run holds: Ctrl-C, the planner worker, viser, and what to close first."""

    ctrl_c: CtrlC
    planner: PlannerWorker
    server: object | None = None
    closers: list[Callable[[], None]] = field(default_factory=list)
    """Closed in reverse order before the planner and viser stop (episode runner, demo)."""


@contextlib.contextmanager
def session(
    host: str, port: int, camera_position=CAMERA_POSITION, look_at=CAMERA_LOOK_AT
) -> Iterator[Session]:
    """Ctrl-C handling, the planner worker and viser for one app run; everything stopped in order after.

    Ctrl-C inside the block ends it quietly ("stopping ..."); a second Ctrl-C during shutdown
    must not leave orphans (worker processes, viser's thread), so shutdown goes on regardless.
    """
    ctrl_c = CtrlC()
    previous = signal.signal(signal.SIGINT, ctrl_c)
    run = Session(ctrl_c, start_planner())  # first: it loads Baxter in its own process meanwhile
    try:
        run.server = server = start_server(host, port, camera_position, look_at)
        shown_host = "localhost" if host in ("0.0.0.0", "") else host
        print(f"Dressing assistant: http://{shown_host}:{server.get_port()}  (Ctrl-C to stop)", flush=True)
        yield run
    except KeyboardInterrupt:
        pass
    finally:
        if ctrl_c.pressed:
            print("\nstopping ...", flush=True)
        with contextlib.suppress(KeyboardInterrupt):
            for close in reversed(run.closers):
                close()
            run.planner.close()
            if run.server is not None:
                run.server.stop()  # type: ignore[attr-defined]
            time.sleep(0.05)  # let viser's thread print its last line before the prompt returns
        signal.signal(signal.SIGINT, previous)


def _loop(demo: ReachDemo, clock: WallClock, seconds: float | None, fps: float, ctrl_c: CtrlC) -> None:
    end = None if seconds is None else clock.now() + seconds
    period = 1.0 / fps
    tick = clock.now()
    while not ctrl_c.pressed and (end is None or clock.now() < end):
        demo.step()
        tick = max(tick + period, clock.now())  # never try to catch up on missed frames
        clock.sleep_until(tick)


def main(args: argparse.Namespace) -> int:
    seconds = getattr(args, "headless_seconds", None)
    if seconds is not None and not (np.isfinite(seconds) and seconds > 0):
        print(f"error: --headless-seconds must be > 0; got {seconds}", file=sys.stderr)
        return 2
    load_template(args.task)  # a bad task name fails here, before anything starts
    check_binding_of(args)  # before anything binds: no admin account, no network address
    if getattr(args, "demo", None) == "reach":
        return _main_reach(args, seconds)
    from app.ui import live_app

    return live_app.main(args, seconds)


def check_binding_of(args: argparse.Namespace) -> None:
    """BindingRefusedError (the CLI prints it, exit 2) if ``--host`` is not loopback and the
    database has no admin account (app.auth.binding)."""
    from app.auth.binding import check_binding, is_loopback

    if is_loopback(args.host):
        return
    from app.storage.db import create_engine_for, init_db

    engine = create_engine_for(getattr(args, "db", None))
    try:
        init_db(engine)
        check_binding(args.host, engine, getattr(args, "db", None))
    finally:
        engine.dispose()


def _main_reach(args: argparse.Namespace, seconds: float | None) -> int:
    settings = DemoSettings(task=args.task, seed=args.seed, placement=START_PLACEMENT)
    with session(args.host, args.port) as run:
        commands: queue.Queue = queue.Queue()
        p = settings.placement
        panel = ControlPanel(run.server, commands, (p.x, p.y, p.yaw), task=args.task)
        panel.set_status("Loading Baxter ...")
        view = SceneView(run.server)
        clock = WallClock()
        demo = ReachDemo(view, run.planner, default_baxter(), settings, panel, clock, commands)
        run.closers.append(demo.close)
        panel.set_status("Starting the planner ...")
        _warm_up(run.planner, panel)
        demo.start()
        _loop(demo, clock, seconds, settings.fps, run.ctrl_c)
    return 0
