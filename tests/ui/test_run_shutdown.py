"""``python -m app run``'s shutdown: Ctrl-C held down while the app stops runs every closer, quietly.

In process: the run session of app.ui.run with its real planner worker and viser server; the
signals are real SIGINTs to this process, sent every few milliseconds from another thread.
"""

from __future__ import annotations

import os
import signal
import socket
import threading
import time

import pytest

from app.ui.run import CtrlC, session

pytest.importorskip("viser")


def _busy(seconds: float) -> None:
    end = time.monotonic() + seconds
    while time.monotonic() < end:  # working, as a runner storing its episode does: signals land here
        pass


def test_ctrl_c_held_down_through_shutdown_runs_every_closer_and_prints_no_traceback(capfd):
    after: list[int] = []
    pytest_handler = signal.signal(signal.SIGINT, lambda s, f: after.append(s))  # what session restores
    held, done = threading.Event(), threading.Event()

    def hold_ctrl_c() -> None:
        held.wait()
        while not done.is_set():
            os.kill(os.getpid(), signal.SIGINT)
            time.sleep(0.003)

    presser = threading.Thread(target=hold_ctrl_c, daemon=True)
    presser.start()
    closed: list[str] = []

    def closer(name: str):
        def close() -> None:
            _busy(0.3)
            closed.append(name)

        return close

    try:
        with session("127.0.0.1", 0) as run:
            port = run.server.get_port()
            run.closers += [closer("screen"), closer("runner")]
            held.set()
            while not run.ctrl_c.pressed:  # the app runs until Ctrl-C
                time.sleep(0.01)
            _busy(0.2)  # the draw loop's last frame, pressed again meanwhile
    finally:
        done.set()
        presser.join()
        signal.signal(signal.SIGINT, pytest_handler)
    assert closed == ["runner", "screen"], "every closer ran, in reverse order"
    assert run.planner is not None and run.planner.pid is None, "the planner worker was stopped"
    with pytest.raises(OSError), socket.create_connection(("127.0.0.1", port), timeout=2):
        pass  # viser stopped
    out, err = capfd.readouterr()
    assert "stopping" in out
    for bad in ("Traceback", "Exception ignored", "KeyboardInterrupt"):
        assert bad not in out + err, out + err


def test_a_press_python_would_print_as_ignored_is_dropped_and_other_errors_are_not():
    class Unraisable:
        def __init__(self, exc: BaseException):
            self.exc_value = exc

    seen: list[BaseException] = []
    ctrl_c = CtrlC()
    hook = ctrl_c.unraisable(lambda u: seen.append(u.exc_value))
    hook(Unraisable(KeyboardInterrupt()))  # not pressed: not ours, passed on
    ctrl_c.pressed = True
    hook(Unraisable(KeyboardInterrupt()))  # raised by a press inside a finalizer: dropped
    hook(Unraisable(ValueError("a real error")))
    assert [type(e) for e in seen] == [KeyboardInterrupt, ValueError]


def _pool_job(_: int) -> int:
    os.kill(os.getppid(), 0)  # the parent is alive
    os.kill(os.getpid(), signal.SIGINT)  # Ctrl-C reaches the whole group, workers too
    time.sleep(0.05)
    return os.getpid()


def test_forked_workers_ignore_ctrl_c_and_end_when_their_pool_ends_them(capfd):
    """A forked pool (the feasible-set build) inherits the handler: Ctrl-C must not print a
    KeyboardInterrupt traceback from each worker, and the pool's SIGTERM must still end them."""
    import multiprocessing as mp

    ctrl_c = CtrlC()
    previous = signal.signal(signal.SIGINT, ctrl_c), signal.signal(signal.SIGTERM, ctrl_c)
    try:
        for raising in (True, False):  # forked while the app starts, and while it runs
            ctrl_c.raising = raising
            pool = mp.get_context("fork").Pool(2)
            ctrl_c.raising = False  # here, in the parent, a stray signal must not end the test run
            with pool:
                # a worker killed by its KeyboardInterrupt loses its job: a timeout, not a hang
                pids = set(pool.map_async(_pool_job, range(4)).get(timeout=60))
                workers = list(pool._pool)
            for w in workers:
                w.join(timeout=10)
                assert w.exitcode is not None, "a worker outlived its pool"
            assert pids and not ctrl_c.pressed, "a worker's Ctrl-C is not the app's"
    finally:
        signal.signal(signal.SIGINT, previous[0])
        signal.signal(signal.SIGTERM, previous[1])
    out, err = capfd.readouterr()
    assert "Traceback" not in out + err and "KeyboardInterrupt" not in out + err, out + err


def test_a_forked_worker_has_the_default_sigterm_and_ignores_ctrl_c_from_the_start():
    """Set at the fork, not in a Python handler: a worker blocked in C (on a lock another thread
    held at the fork) runs no handler, and would outlive its pool's SIGTERM (terminate() hangs)."""
    ctrl_c = CtrlC()
    previous = signal.signal(signal.SIGINT, ctrl_c), signal.signal(signal.SIGTERM, ctrl_c)
    try:
        read, write = os.pipe()
        pid = os.fork()
        if pid == 0:  # the child: report its handlers, then exit without running pytest's teardown
            ok = signal.getsignal(signal.SIGINT) == signal.SIG_IGN
            ok = ok and signal.getsignal(signal.SIGTERM) == signal.SIG_DFL
            os.write(write, b"1" if ok else b"0")
            os._exit(0)
        os.close(write)
        assert os.read(read, 1) == b"1", "the forked worker kept the app's Python handlers"
        os.waitpid(pid, 0)
        os.close(read)
        assert signal.getsignal(signal.SIGTERM) is ctrl_c, "the app itself keeps its handler"
    finally:
        signal.signal(signal.SIGINT, previous[0])
        signal.signal(signal.SIGTERM, previous[1])
