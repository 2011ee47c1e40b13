"""``python -m app run``: live dressing episodes with the simulated user, in viser.

Starts the planner worker (its own process), viser, the episode runner
(its own thread, 30 Hz) and the panel, then draws the runner's snapshots at
``DRAW_HZ`` until Ctrl-C or ``--headless-seconds``. Shutdown in order: the
runner aborts and stores a running episode, then the planner and viser stop.
"""

from __future__ import annotations

import argparse
import contextlib
import signal
import time

from app.clock import WallClock
from app.simuser.profile import available_profiles
from app.ui.live import EpisodeRunner, LiveSettings, StartEpisode
from app.ui.live_panel import LivePanel
from app.ui.live_store import LiveStorage
from app.ui.live_view import LiveView
from app.ui.run import CtrlC, start_planner, start_server
from app.ui.scene import SceneView

DRAW_HZ = 15.0  # [1/s] scene and panel updates sent to the browsers
# The first view: from the person's front left, aimed right of the scene so that the panel
# does not cover the person (who starts at x = 1.35 m and comes closer).
CAMERA_POSITION = (2.9, -2.3, 2.1)  # [m]
CAMERA_LOOK_AT = (0.75, 0.35, 0.95)  # [m]


def _draw_loop(view: LiveView, runner: EpisodeRunner, seconds: float | None, ctrl_c: CtrlC) -> None:
    clock = WallClock()
    end = None if seconds is None else clock.now() + seconds
    due = clock.now()
    while not ctrl_c.pressed and (end is None or clock.now() < end):
        view.draw(runner.state)
        due = max(due + 1.0 / DRAW_HZ, clock.now())
        clock.sleep_until(due if end is None else min(due, end))


def _feasible_params(args: argparse.Namespace):
    if not getattr(args, "coarse", False):
        return None
    from app.experiments.cli import COARSE

    return COARSE


def main(args: argparse.Namespace, seconds: float | None) -> int:
    ctrl_c = CtrlC()
    previous = signal.signal(signal.SIGINT, ctrl_c)
    settings = LiveSettings(task=args.task, seed=args.seed)
    planner = start_planner()  # first: it loads Baxter in its own process meanwhile
    server = runner = None
    try:
        server = start_server(args.host, args.port, CAMERA_POSITION, CAMERA_LOOK_AT)
        shown_host = "localhost" if args.host in ("0.0.0.0", "") else args.host
        print(f"Dressing assistant: http://{shown_host}:{server.get_port()}  (Ctrl-C to stop)", flush=True)
        storage = LiveStorage(getattr(args, "db", None))
        if storage.warning:
            print(storage.warning, flush=True)
        runner = EpisodeRunner(planner, settings, storage=storage, feasible_params=_feasible_params(args))
        panel = LivePanel(
            server, runner.put, available_profiles(), settings.profile, settings.policy, settings.start
        )
        runner.put(StartEpisode(settings.profile, settings.policy))
        runner.start()  # the planner and feasible sets get ready while the meshes load
        panel.set_status("Loading Baxter ...")
        view = LiveView(server, SceneView(server), panel)
        _draw_loop(view, runner, seconds, ctrl_c)
    except KeyboardInterrupt:
        pass
    finally:
        if ctrl_c.pressed:
            print("\nstopping ...", flush=True)
        with contextlib.suppress(KeyboardInterrupt):  # a second Ctrl-C must not leave orphans
            _shutdown(runner, planner, server)
        signal.signal(signal.SIGINT, previous)
    return 0


def _shutdown(runner: EpisodeRunner | None, planner, server) -> None:
    if runner is not None and not runner.stop():
        print("warning: the episode runner did not stop in time; its episode may be unrecorded", flush=True)
    if planner is not None:
        planner.close()
    if server is not None:
        server.stop()
    time.sleep(0.05)  # let viser's thread print its last line before the prompt returns
