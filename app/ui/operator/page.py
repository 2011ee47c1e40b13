"""``python -m app run``: the operator's console (live episodes) in viser.

Starts the planner worker (its own process), viser, the session runner
(its own thread, 30 Hz) and one panel per browser, then draws the runner's
snapshots at ``DRAW_HZ`` until Ctrl-C or ``--headless-seconds``. Shutdown in
order: the runner aborts and stores a running episode, then the planner and
viser stop. A browser closing never stops an episode.
"""

from __future__ import annotations

import argparse

from app.clock import WallClock
from app.session.commands import StartEpisode
from app.session.recorder import Recorder
from app.session.runner import LiveSettings, SessionRunner
from app.simuser.profile import available_profiles
from app.tasks.loader import list_templates
from app.ui.gate import start_gate
from app.ui.operator.panel import OperatorPanel
from app.ui.operator.view import OperatorView
from app.ui.run import CtrlC, session
from app.ui.scene import SceneView

DRAW_HZ = 15.0  # [1/s] scene and panel updates sent to the browsers
# The first view: from the person's front left, aimed right of the scene so that the panel
# does not cover the person (who starts at x = 1.35 m and comes closer).
CAMERA_POSITION = (2.9, -2.3, 2.1)  # [m]
CAMERA_LOOK_AT = (0.75, 0.35, 0.95)  # [m]


def _draw_loop(view: OperatorView, runner: SessionRunner, seconds: float | None, ctrl_c: CtrlC) -> None:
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
    settings = LiveSettings(task=args.task, seed=args.seed)
    with session(args.host, args.port, CAMERA_POSITION, CAMERA_LOOK_AT) as run:
        recorder = Recorder(getattr(args, "db", None))
        if recorder.warning:
            print(recorder.warning, flush=True)
        runner = SessionRunner(
            run.planner, settings, recorder=recorder, feasible_params=_feasible_params(args)
        )
        run.closers.append(lambda: _stop(runner))
        profiles, tasks = available_profiles(), list_templates()
        view = OperatorView(run.server, SceneView(run.server), runner.world.baxter)

        def console(client, principal, logout):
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
            )
            view.add_client(client, panel, max((n.seq for n in state.notices), default=0))
            return ConsolePage(client, view)

        gate = start_gate(run, args, recorder, console)
        if gate.warning:
            print(gate.warning, flush=True)
        runner.put(StartEpisode(profile=settings.profile, policy=settings.policy, task=settings.task))
        runner.start()  # the planner and feasible sets get ready while the meshes load
        _draw_loop(view, runner, seconds, run.ctrl_c)
    return 0


class ConsolePage:
    """The console as one of the gate's pages (app.ui.gate): closing it stops drawing its panel."""

    def __init__(self, client, view: OperatorView) -> None:
        self.client, self.view = client, view
        client.camera.position, client.camera.look_at = CAMERA_POSITION, CAMERA_LOOK_AT  # back from a page

    def close(self) -> None:
        self.view.remove_client(self.client.client_id)


def _stop(runner: SessionRunner) -> None:
    if not runner.stop():
        print("warning: the episode runner did not stop in time; its episode may be unrecorded", flush=True)
