"""``python -m app run``: the viser app, and the run session every page starts in.

The operator's console (:mod:`app.ui.operator.page`) starts viser on
``--host``/``--port`` (0: any free port; a taken port is an error: viser
would silently bind the next one), the planner worker, the scene
and the panels, then runs until Ctrl-C (or for ``--headless-seconds``) and
shuts everything down in order.
"""

from __future__ import annotations

import argparse
import contextlib
import os
import signal
import socket
import sys
import time
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np

from app.errors import InvalidInputError
from app.planning.worker import PlannerWorker
from app.tasks import load_template

if TYPE_CHECKING:
    import viser

Point = tuple[float, float, float]
"""A point [m] in the world (the camera's position, where it looks)."""
UnraisableHook = Callable[["sys.UnraisableHookArgs"], object]
CAMERA_POSITION = (2.4, -2.0, 1.9)  # [m] the operator's first view: from the person's front left
CAMERA_LOOK_AT = (0.35, 0.0, 1.1)


def start_server(
    host: str, port: int, camera_position: Point = CAMERA_POSITION, look_at: Point = CAMERA_LOOK_AT
) -> viser.ViserServer:
    """A viser server (-> viser.ViserServer) with the panel's label and the first camera view."""
    import viser

    server = viser.ViserServer(host=host, port=port, verbose=False)
    if port != 0 and server.get_port() != port:  # viser moves to the next free port without a word
        moved_to = server.get_port()
        server.stop()
        raise InvalidInputError(
            f"--port {port} on {host} is taken (viser would have moved to {moved_to}); "
            "valid: a free port, or 0 for any free one"
        )
    server.gui.set_panel_label("Dressing assistant")
    server.initial_camera.position = camera_position
    server.initial_camera.look_at = look_at
    return server


def check_port(host: str, port: int) -> None:
    """InvalidInputError if ``port`` is out of range or taken: before the planner and viser start."""
    if not 0 <= port <= 65535:
        raise InvalidInputError(f"--port must be in [0, 65535]; got {port}")
    if port == 0:
        return
    with socket.socket(socket.AF_INET6 if ":" in host else socket.AF_INET) as s:
        s.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)  # as the server binds: TIME_WAIT is free
        try:
            s.bind((host, port))
        except OSError as e:
            raise InvalidInputError(
                f"--port {port} on {host} is taken ({e.strerror}); valid: a free port, or 0 for any"
            ) from None


def start_planner() -> PlannerWorker:
    """The worker process, started with SIGINT ignored so that Ctrl-C reaches only this process."""
    previous = signal.signal(signal.SIGINT, signal.SIG_IGN)
    try:
        return PlannerWorker()
    finally:
        signal.signal(signal.SIGINT, previous)


class CtrlC:
    """SIGINT and SIGTERM: remember the press; raise KeyboardInterrupt only while the app starts.

    Python's own handler raises KeyboardInterrupt wherever the main thread is. Inside a finalizer
    (``__del__``, a weakref callback, the garbage collector) or an atexit function Python prints
    it as "ignored", with its traceback, and goes on; inside a closer it skips the closers after
    it. So the handler raises only while the app starts (loading Baxter's meshes takes seconds;
    some loaders swallow KeyboardInterrupt, hence the flag too). Once the app runs (the draw loop
    looks at the flag 15 times a second) and through the whole shutdown it only sets the flag,
    and a KeyboardInterrupt that Python would print as ignored is dropped (:meth:`unraisable`):
    the press is not lost, shutdown is already under way or about to be.

    A process forked from the app (the feasible-set build's worker pool) does not keep it: there
    Ctrl-C, which reaches the whole process group, is ignored (the app ends its workers), and
    SIGTERM is the default (the pool ends its workers so). Both are set in the child as it is
    forked (:func:`_forked_child_signals`), not by this handler when a signal comes: a worker
    blocked in C on a lock some other thread of the app held at the fork never runs a Python
    handler, so it would outlive SIGTERM and its pool's terminate() would wait for it forever.
    """

    def __init__(self) -> None:
        self.pressed = False
        self.raising = True
        """Raise KeyboardInterrupt on a press (while starting); else only set ``pressed``."""

    def __call__(self, signum: int, frame: object) -> None:
        self.pressed = True
        if self.raising:
            raise KeyboardInterrupt

    def unraisable(self, previous: UnraisableHook) -> UnraisableHook:
        """A ``sys.unraisablehook`` that drops the KeyboardInterrupt of a press, passing on the rest."""

        def hook(unraisable: sys.UnraisableHookArgs) -> None:
            if not (self.pressed and isinstance(unraisable.exc_value, KeyboardInterrupt)):
                previous(unraisable)

        return hook


def _forked_child_signals() -> None:
    """In a process just forked from the app: Ctrl-C ignored, SIGTERM the default (see CtrlC)."""
    for signum, then in ((signal.SIGINT, signal.SIG_IGN), (signal.SIGTERM, signal.SIG_DFL)):
        if isinstance(signal.getsignal(signum), CtrlC):
            signal.signal(signum, then)


os.register_at_fork(after_in_child=_forked_child_signals)


@dataclass
class Session:
    """What an app run holds: Ctrl-C, the planner worker, viser, and what to close first."""

    ctrl_c: CtrlC
    planner: PlannerWorker | None = None
    server: viser.ViserServer | None = None
    closers: list[Callable[[], None]] = field(default_factory=list)
    """Closed in reverse order before the planner and viser stop (episode runner, demo)."""


@contextlib.contextmanager
def session(
    host: str, port: int, camera_position: Point = CAMERA_POSITION, look_at: Point = CAMERA_LOOK_AT
) -> Iterator[Session]:
    """Ctrl-C handling, the planner worker and viser for one app run; everything stopped in order after.

    Ctrl-C inside the block ends it quietly ("stopping ..."); further presses during shutdown
    change nothing (:class:`CtrlC`): every closer runs, so no orphan is left (worker processes,
    viser's thread) and nothing is printed but "stopping ...".
    """
    ctrl_c = CtrlC()
    previous = signal.signal(signal.SIGINT, ctrl_c)
    previous_term = signal.signal(signal.SIGTERM, ctrl_c)  # kill / systemd stop: as Ctrl-C
    previous_hook = sys.unraisablehook
    sys.unraisablehook = ctrl_c.unraisable(previous_hook)
    run = Session(ctrl_c)
    try:
        run.planner = start_planner()  # first: it loads Baxter in its own process meanwhile
        run.server = server = start_server(host, port, camera_position, look_at)
        shown_host = "localhost" if host in ("0.0.0.0", "") else host
        print(f"Dressing assistant: http://{shown_host}:{server.get_port()}  (Ctrl-C to stop)", flush=True)
        yield run
    except KeyboardInterrupt:
        pass
    finally:
        ctrl_c.raising = False  # from here on a press only sets the flag: every closer runs
        if ctrl_c.pressed:
            print("\nstopping ...", flush=True)
        closers = list(reversed(run.closers))
        if run.planner is not None:
            closers.append(run.planner.close)
        if run.server is not None:
            closers.append(run.server.stop)
        for close in closers:
            with contextlib.suppress(KeyboardInterrupt):  # raised by another handler, if any
                close()
        time.sleep(0.05)  # let viser's thread print its last line before the prompt returns
        signal.signal(signal.SIGINT, previous)
        signal.signal(signal.SIGTERM, previous_term)
        sys.unraisablehook = previous_hook


def main(args: argparse.Namespace) -> int:
    seconds = getattr(args, "headless_seconds", None)
    if seconds is not None and not (np.isfinite(seconds) and seconds > 0):
        print(f"error: --headless-seconds must be > 0; got {seconds}", file=sys.stderr)
        return 2
    load_template(args.task)  # a bad task name fails here, before anything starts
    check_database_url(getattr(args, "db", None))
    check_binding_of(args)  # before anything binds: no admin account, no network address
    check_port(args.host, args.port)
    from app.ui.operator import page

    return page.main(args, seconds)


def check_database_url(url: str | None) -> None:
    """StorageError (the CLI prints it, exit 2) for a ``--db`` that can never work: not a URL, a
    driver not installed, a SQLite folder that cannot be made. Such a typo would otherwise run
    every episode unrecorded. A server that does not answer is not refused here: the console
    starts, says so (and in the browser) and runs unrecorded, as for an outage later."""
    if url is None:
        return
    from app.storage.db import create_engine_for

    create_engine_for(url).dispose()  # makes no connection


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
