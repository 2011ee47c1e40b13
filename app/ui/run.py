"""``python -m app run``: the viser app. For now the reach demo (:mod:`app.ui.reach_demo`).

Starts viser on ``--host``/``--port`` (0: any free port; a taken port makes
viser bind the next one, so the URL printed is the real one), the planner
worker, the scene and the panel, then runs the demo's loop until Ctrl-C (or
for ``--headless-seconds``) and shuts everything down in order.
"""

from __future__ import annotations

import argparse
import contextlib
import queue
import signal
import sys
import time

import numpy as np

from app.body.person import Placement
from app.clock import WallClock
from app.planning.worker import PlannerWorker
from app.robot.model import default_baxter
from app.ui.panel import ControlPanel
from app.ui.reach_demo import DemoSettings, ReachDemo
from app.ui.scene import SceneView

CAMERA_POSITION = (2.4, -2.0, 1.9)  # [m] the operator's first view: from the person's front left
CAMERA_LOOK_AT = (0.35, 0.0, 1.1)
# Where the simulated person starts. Nearer than ~0.9 m, Baxter's home pose (models/robot/baxter.toml,
# grippers at x = 0.77 m) is already inside the person's safety margin and every plan fails at the start.
START_PLACEMENT = Placement(0.95, 0.0, 0.0)


def _start_server(host: str, port: int):  # -> viser.ViserServer
    import viser

    server = viser.ViserServer(host=host, port=port, verbose=False)
    server.gui.set_panel_label("Dressing assistant")
    server.initial_camera.position = CAMERA_POSITION
    server.initial_camera.look_at = CAMERA_LOOK_AT
    return server


def _start_planner() -> PlannerWorker:
    """The worker process, started with SIGINT ignored so that Ctrl-C reaches only this process."""
    previous = signal.signal(signal.SIGINT, signal.SIG_IGN)
    try:
        return PlannerWorker()
    finally:
        signal.signal(signal.SIGINT, previous)


def _loop(demo: ReachDemo, clock: WallClock, seconds: float | None, fps: float) -> None:
    end = None if seconds is None else clock.now() + seconds
    period = 1.0 / fps
    tick = clock.now()
    while end is None or clock.now() < end:
        demo.step()
        tick = max(tick + period, clock.now())  # never try to catch up on missed frames
        clock.sleep_until(tick)


def main(args: argparse.Namespace) -> int:
    seconds = getattr(args, "headless_seconds", None)
    if seconds is not None and not (np.isfinite(seconds) and seconds > 0):
        print(f"error: --headless-seconds must be > 0; got {seconds}", file=sys.stderr)
        return 2
    settings = DemoSettings(task=args.task, seed=args.seed, placement=START_PLACEMENT)
    server = _start_server(args.host, args.port)
    shown_host = "localhost" if args.host in ("0.0.0.0", "") else args.host
    print(f"Dressing assistant: http://{shown_host}:{server.get_port()}  (Ctrl-C to stop)", flush=True)
    planner = demo = None
    try:
        planner = _start_planner()
        view = SceneView(server)
        commands: queue.Queue = queue.Queue()
        p = settings.placement
        panel = ControlPanel(server, commands, (p.x, p.y, p.yaw), task=args.task)
        clock = WallClock()
        demo = ReachDemo(view, planner, default_baxter(), settings, panel, clock, commands)
        demo.start()
        _loop(demo, clock, seconds, settings.fps)
    except KeyboardInterrupt:
        print("\nstopping ...", flush=True)
    finally:
        with contextlib.suppress(KeyboardInterrupt):  # a second Ctrl-C must not leave orphans
            _shutdown(demo, planner, server)
    return 0


def _shutdown(demo: ReachDemo | None, planner: PlannerWorker | None, server) -> None:
    if demo is not None:
        demo.close()
    if planner is not None:
        planner.close()
    server.stop()
    time.sleep(0.05)  # let viser's thread print its last line before the prompt returns
