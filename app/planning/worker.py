"""The planner in a separate process, behind the typed PlanRequest -> PlanResult.

Why: a Python validity checker holds the GIL for the whole RRT-Connect solve,
so planning in the UI's process makes the UI stutter (LIBRARY_NOTES). The
worker is a ``spawn`` process (no inherited threads or sockets), started
once; it loads Baxter and builds the planner before it says "ready".

Protocol (one pipe, one request at a time: calls from several threads are
serialised; messages are tuples):

- parent -> worker: ``("grid", token, grid)``, ``("plan", id, request, token)``,
  ``("stats", id)``, ``("close",)``;
- worker -> parent: ``("ready", pid, load_ms)``, ``("grid_ready", token, ms)``,
  ``("result", id, PlanResult)``, ``("invalid", id, message)`` (bad input:
  re-raised in the caller as :class:`InvalidInputError`), ``("stats", id,
  dict)``, ``("fatal", message)``.

A grid is sent once and then named by its token: the request itself travels
without it, and the worker keeps the same grid object, so its planner does
not rebuild the octree. On receipt the worker builds the grid's octree at
once (``Planner.preload``), so a grid sent ahead with :meth:`set_grid`
(e.g. when the person stops) costs the next request nothing.

A worker that dies (crash, SIGKILL) is reported as a PlanResult with status
"error"; one that does not answer within its budgets' wall-clock cap
(``PlanRequest.wall_cap_s``) plus a margin is killed and reported as
"timeout". Either way a new worker is started at once, so the next request
works.
"""

from __future__ import annotations

import contextlib
import functools
import multiprocessing as mp
import os
import resource
import threading
import time
import traceback
from collections.abc import Callable
from dataclasses import replace
from multiprocessing.connection import Connection, wait
from typing import Any, TypeVar

from app.body.occupancy import OccupancyGrid
from app.errors import InvalidInputError, PlanningError
from app.planning.types import PlanRequest, PlanResult, PlanStatus

T = TypeVar("T")
Message = tuple[Any, ...]
"""A message on the worker's pipe: (kind, request id, payload...)."""

DIED = "_died"  # what _receive says when the worker is gone
DEFAULT_MARGIN_S = 2.0  # [s] beyond the request's budgets: IK, re-check, timing, messages
DEFAULT_START_TIMEOUT_S = 120.0  # [s] loading Baxter on a busy 2-core machine


def default_planner(settings: Any = None) -> Any:
    """Factory run in the worker: the in-process :class:`~app.planning.planner.Planner`, warmed up.

    Pass settings with ``functools.partial(default_planner, PlannerSettings(...))``.
    """
    from app.planning.planner import Planner

    planner = Planner(settings=settings)
    planner.warm_up()
    return planner


def _peak_rss_mb() -> float:
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0  # Linux: KiB


def _serve(conn: Connection, factory: Callable[[], Any]) -> None:
    """The worker's loop (runs in the child process)."""
    t0 = time.perf_counter()
    try:
        planner = factory()
    except Exception as e:  # report and exit: the parent turns it into a PlanningError
        conn.send(("fatal", f"the planner could not start: {type(e).__name__}: {e}"))
        return
    conn.send(("ready", os.getpid(), (time.perf_counter() - t0) * 1e3))
    grids: dict[int, OccupancyGrid | None] = {}
    while True:
        try:
            msg = conn.recv()
        except (EOFError, OSError):  # the parent went away
            return
        kind = msg[0]
        if kind == "close":
            return
        if kind == "grid":
            grids.clear()  # only the newest grid is kept
            grids[msg[1]] = msg[2]
            t = time.perf_counter()
            preload = getattr(planner, "preload", None)
            if preload is not None and msg[2] is not None:
                preload(msg[2])
            conn.send(("grid_ready", msg[1], (time.perf_counter() - t) * 1e3))
        elif kind == "plan":
            conn.send(_answer(planner, msg[1], msg[2], grids.get(msg[3])))
        elif kind == "stats":
            checks = sum(c.checks for c in getattr(planner, "_checkers", {}).values())
            builds = getattr(planner, "environment_builds", 0)
            stats = {"pid": os.getpid(), "peak_rss_mb": _peak_rss_mb(), "checks": checks, "builds": builds}
            conn.send(("stats", msg[1], stats))


def _answer(planner: Any, rid: int, request: PlanRequest, grid: OccupancyGrid | None) -> Message:
    try:
        if grid is not None:
            request = replace(request, grid=grid)
        return ("result", rid, planner.plan(request))
    except InvalidInputError as e:
        return ("invalid", rid, str(e))
    except Exception as e:  # the planner's bug must not kill the worker: report it
        where = traceback.extract_tb(e.__traceback__)[-1]
        reason = f"planner raised {type(e).__name__}: {e} (at {where.filename}:{where.lineno})"
        return ("result", rid, PlanResult.failure("error", reason))


def _serialized(method: Callable[..., T]) -> Callable[..., T]:
    """Run the method under the worker's lock (GUI callbacks may call from several threads)."""

    @functools.wraps(method)
    def locked(self: PlannerWorker, *args: Any, **kwargs: Any) -> T:
        with self._lock:
            return method(self, *args, **kwargs)

    return locked


class PlannerWorker:
    """A planner process: ``plan(request) -> PlanResult``, never hanging, restarted after a crash."""

    def __init__(
        self,
        factory: Callable[[], Any] = default_planner,
        margin_s: float = DEFAULT_MARGIN_S,
        start_timeout_s: float = DEFAULT_START_TIMEOUT_S,
        context: str = "spawn",
    ):
        """``factory`` (picklable, top level) builds the planner inside the worker."""
        self._ctx: Any = mp.get_context(context)  # typeshed's BaseContext lacks Process (a context has it)
        self._factory = factory
        self.margin_s = margin_s
        self.start_timeout_s = start_timeout_s
        self.restarts = 0
        """Workers started after the first (crashes and overruns)."""
        self.load_ms = 0.0
        """How long the current worker took to load the robot and planner [ms]."""
        self._proc: Any = None
        self._conn: Connection | None = None
        self._ready = False
        self._rid = 0
        self._lock = threading.RLock()  # one request at a time, whichever thread asks
        self._grid_token = 0
        self._grid_sent: OccupancyGrid | None = None
        self._start()

    # --- lifecycle -----------------------------------------------------------------------------

    def _start(self) -> None:
        parent, child = self._ctx.Pipe(duplex=True)
        proc = self._ctx.Process(
            target=_serve, args=(child, self._factory), name="planner-worker", daemon=True
        )
        proc.start()
        child.close()
        self._proc, self._conn, self._ready = proc, parent, False
        self._grid_sent = None

    def _restart(self) -> None:
        self._kill()
        self.restarts += 1
        self._start()

    def _kill(self) -> None:
        if self._proc is not None and self._proc.is_alive():
            self._proc.kill()
        if self._proc is not None:
            self._proc.join(timeout=5.0)
        if self._conn is not None:
            self._conn.close()
        self._proc = self._conn = None

    @property
    def pid(self) -> int | None:
        """Process id of the current worker (None once closed)."""
        return None if self._proc is None else self._proc.pid

    @_serialized
    def warm_up(self, timeout_s: float | None = None) -> float:
        """Wait until the worker has loaded the robot; returns its load time [ms]."""
        self._ensure_ready(self.start_timeout_s if timeout_s is None else timeout_s)
        return self.load_ms

    def _ensure_ready(self, timeout_s: float) -> None:
        if self._proc is None:
            raise PlanningError("the planner worker is closed")
        if self._ready:
            return
        msg = self._receive(timeout_s)
        if msg is None or msg[0] != "ready":  # timeout, death or "fatal"
            why = msg[1] if msg is not None and msg[0] == "fatal" else "it did not start in time or died"
            self._restart()
            raise PlanningError(f"the planner worker is not available: {why}")
        self.load_ms = float(msg[2])
        self._ready = True

    @_serialized
    def close(self) -> None:
        """Stop the worker (politely, then by force)."""
        if self._proc is None:
            return
        try:
            assert self._conn is not None
            self._conn.send(("close",))
            self._proc.join(timeout=2.0)
        except (OSError, ValueError):
            pass
        self._kill()

    def __enter__(self) -> PlannerWorker:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def __del__(self) -> None:
        with contextlib.suppress(Exception):
            self.close()

    # --- requests ------------------------------------------------------------------------------

    def _receive(self, timeout_s: float) -> Message | None:
        """Next message; ``(DIED,)`` when the worker is gone; None when ``timeout_s`` passed."""
        assert self._conn is not None and self._proc is not None
        ready = wait([self._conn, self._proc.sentinel], timeout=timeout_s)
        if self._conn in ready:
            try:
                msg: Message = self._conn.recv()
                return msg
            except (EOFError, OSError):  # its end of the pipe closed: it died (maybe not yet reaped)
                return (DIED,)
        return (DIED,) if ready else None

    def _send_grid(self, grid: OccupancyGrid | None) -> int:
        """Token naming ``grid`` in the worker, sending it only when it changed."""
        assert self._conn is not None
        if grid is None:
            return 0
        if grid is not self._grid_sent:
            self._grid_token += 1
            self._conn.send(("grid", self._grid_token, grid))
            self._grid_sent = grid
        return self._grid_token

    @_serialized
    def set_grid(
        self, grid: OccupancyGrid | None, wait: bool = False, timeout_s: float = 10.0
    ) -> float | None:
        """Send a grid ahead of the requests that will use it (e.g. when the person stops).

        With ``wait``, block until the worker has built its octree and return that time [ms]
        (None if it did not answer within ``timeout_s``; the next request then reports it).
        """
        self._ensure_ready(self.start_timeout_s)
        sent = grid is not None and grid is not self._grid_sent
        token = self._send_grid(grid)
        if not (wait and sent):
            return 0.0 if wait else None
        msg = self._await("grid_ready", token, timeout_s)
        return None if msg is None else float(msg[2])

    @_serialized
    def plan(self, request: PlanRequest, timeout_s: float | None = None) -> PlanResult:
        """Plan in the worker. ``timeout_s`` default: the budgets' wall-clock cap plus ``margin_s``."""
        if not isinstance(request, PlanRequest):
            raise InvalidInputError(f"plan() needs a PlanRequest; got {type(request).__name__}")
        try:
            self._ensure_ready(self.start_timeout_s)
        except PlanningError as e:
            return PlanResult.failure("error", str(e))
        t0 = time.perf_counter()
        limit = request.wall_cap_s + self.margin_s if timeout_s is None else float(timeout_s)
        self._rid += 1
        try:
            token = self._send_grid(request.grid)
            assert self._conn is not None  # _ensure_ready started the worker
            self._conn.send(("plan", self._rid, replace(request, grid=None), token))
        except (OSError, ValueError):
            return self._failed("error", "the planner worker's pipe broke before the request was sent")
        while True:
            msg = self._receive(max(0.0, limit - (time.perf_counter() - t0)))
            if msg is None:
                return self._failed("timeout", f"the planner did not answer within {limit:.2f} s")
            if msg[0] == DIED:
                assert self._proc is not None
                self._proc.join(timeout=1.0)
                return self._failed("error", f"the planner worker died (exit code {self._proc.exitcode})")
            if msg[0] not in ("result", "invalid") or msg[1] != self._rid:
                continue  # a grid acknowledgement, or a late answer to an earlier request
            if msg[0] == "invalid":
                raise InvalidInputError(msg[2])
            result: PlanResult = msg[2]
            return result

    def _failed(self, status: PlanStatus, reason: str) -> PlanResult:
        self._restart()
        return PlanResult.failure(status, f"{reason}; the worker was restarted")

    @_serialized
    def stats(self, timeout_s: float = 5.0) -> dict[str, Any]:
        """The worker's pid, peak resident memory [MB], validity checks and octree builds so far."""
        self._ensure_ready(self.start_timeout_s)
        self._rid += 1
        assert self._conn is not None
        self._conn.send(("stats", self._rid))
        msg = self._await("stats", self._rid, timeout_s)
        if msg is None:
            raise PlanningError("the planner worker did not report its statistics")
        stats: dict[str, Any] = msg[2]
        return stats

    def _await(self, kind: str, key: int, timeout_s: float) -> Message | None:
        """The message (kind, key, ...), skipping others; None on timeout or the worker's death."""
        t0 = time.perf_counter()
        while (left := timeout_s - (time.perf_counter() - t0)) > 0:
            msg = self._receive(left)
            if msg is None or msg[0] == DIED:
                return None
            if msg[0] == kind and msg[1] == key:
                return msg
        return None
