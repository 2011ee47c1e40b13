"""The feasible set built in worker processes is the set of building it one cell after the other.

P is built coarse to fine and then grown at its frontier by thorough IK, each
frontier cell hinted by its first feasible neighbour, where a cell found
feasible earlier in the same round is a later cell's hint. The build runs
those rounds in parallel, a cell as soon as its hint is known; these tests
compare it with the plain serial loop (the build as it was before), on small
lattices of three bodies whose frontiers grow over several rounds.
"""

from __future__ import annotations

import os
import threading
import time

import numpy as np
import pytest

from app.feasible import placements
from app.feasible.placements import BodySize, FeasibleSetParams, _neighbours, _next_to

# IK's time budget so wide that it never ends a search (on a busy host a 30 ms one can, in wall
# time: then two runs differ however they are ordered)
LATTICE = FeasibleSetParams(
    x_range=(0.5, 1.1), y_range=(-0.4, 0.4), yaw_range_deg=(-40, 40), n_x=9, n_y=9, n_yaw=4, ik_budget_s=5.0
)
_CHECK = placements._PlacementChecker.check
CASES = [
    ("jacket_sleeve", BodySize(1.85, False)),
    ("backpack", BodySize(1.7, False)),
    ("jacket_sleeve", BodySize(1.7, True)),
]


def _serial(template: str, body: BodySize, params: FeasibleSetParams) -> tuple[np.ndarray, int]:
    """The serial build: quick chunks in order, then each frontier cell in ascending order."""
    n, shape = params.n_candidates, (params.n_x, params.n_y, params.n_yaw)
    ix, iy, _ = np.unravel_index(np.arange(n), shape)
    coarse = np.flatnonzero((ix % 2 == 0) & (iy % 2 == 0))
    checker = placements._checker_for(template, body, params)

    def quick(indices: np.ndarray) -> dict[int, list[np.ndarray]]:
        found: dict[int, list[np.ndarray]] = {}
        for part in np.array_split(indices, max(1, min(40, len(indices) // 100))):
            found.update(placements._quick_chunk((template, body, params, part)))
        return found

    try:
        solutions = quick(coarse)
        ok_coarse = np.zeros(shape, dtype=bool)
        ok_coarse.ravel()[list(solutions)] = True
        near = np.zeros(shape, dtype=bool)
        for dx in (-1, 0, 1):
            for dy in (-1, 0, 1):
                near |= np.roll(np.roll(ok_coarse, dx, axis=0), dy, axis=1)
        solutions.update(quick(np.setdiff1d(np.flatnonzero(near.ravel()), coarse)))
        ok = np.zeros(n, dtype=bool)
        ok[list(solutions)] = True
        checker.solutions.update(solutions)
        tried = np.zeros(n, dtype=bool)
        rounds = 0
        for _ in range(4):
            frontier = np.flatnonzero(~ok & ~tried & _next_to(ok, shape) & checker.reachable)
            grown = False
            for i in frontier:
                tried[i] = True
                hint = next(checker.solutions[j] for j in _neighbours(int(i), shape) if ok[j])
                if checker.check(int(i), thorough=True, hint=hint):
                    ok[i] = grown = True
            rounds += grown
            if not grown:
                break
    finally:
        placements._CHECKERS.clear()
    return ok, rounds


def _recording(monkeypatch) -> dict[int, tuple[bytes, bool]]:
    """Every thorough check made in this process: cell -> (its hint's bytes, the answer)."""
    seen: dict[int, tuple[bytes, bool]] = {}

    def recorded(self, i, thorough, hint):
        ok = _CHECK(self, i, thorough, hint)
        if thorough:
            assert i not in seen, f"cell {i} checked thoroughly twice"
            seen[i] = (b"".join(q.tobytes() for q in hint or ()), ok)
        return ok

    monkeypatch.setattr(placements._PlacementChecker, "check", recorded)
    return seen


@pytest.mark.parametrize("template, body", CASES)
def test_parallel_build_gives_the_serial_builds_set(template, body, monkeypatch):
    serial_checks = _recording(monkeypatch)
    serial, rounds = _serial(template, body, LATTICE)
    assert serial.any() and not serial.all()
    assert rounds >= 2, "the frontier should grow over rounds, or the test compares little of them"
    serial_checks = dict(serial_checks)
    in_one = _recording(monkeypatch)
    built = placements._check_placements(template, body, LATTICE, None, 1)
    np.testing.assert_array_equal(built, serial, err_msg=f"{template} {body} in one process")
    assert in_one == serial_checks, "every frontier cell checked with the serial build's hint"
    monkeypatch.setattr(placements._PlacementChecker, "check", _CHECK)  # the workers' calls are theirs
    built = placements._check_placements(template, body, LATTICE, None, 2)
    np.testing.assert_array_equal(built, serial, err_msg=f"{template} {body} in two processes")


def test_a_process_with_other_threads_builds_without_forking(monkeypatch):
    """The live app builds P beside its threads: a forked worker could wait for ever on a lock
    one of them held; the build stays in the process, with the same set."""
    import multiprocessing.context as ctx
    import threading

    small = FeasibleSetParams(x_range=(0.6, 1.0), y_range=(-0.3, 0.3), yaw_range_deg=(-20, 20),
                              n_x=5, n_y=5, n_yaw=2, ik_budget_s=5.0)  # fmt: skip
    body = BodySize(1.7, False)
    alone = placements._check_placements("hat", body, small, None, 1)

    def no_fork(*args, **kwargs):
        raise AssertionError("forked a pool beside running threads")

    monkeypatch.setattr(ctx.ForkContext, "Pool", no_fork)
    stop = threading.Event()
    other = threading.Thread(target=stop.wait, daemon=True)
    other.start()
    try:
        beside = placements._check_placements("hat", body, small, None, 2)
    finally:
        stop.set()
        other.join()
    np.testing.assert_array_equal(beside, alone)
    assert alone.any()


_PARENT = os.getpid()
_THOROUGH_CHUNK = placements._thorough_chunk


def _hangs_in_a_worker(job):
    """The frontier's job, except that in a worker process it never answers (as a worker blocked
    on a lock held at the fork: no CPU, no end)."""
    if os.getpid() != _PARENT:
        threading.Event().wait()
    return _THOROUGH_CHUNK(job)


def _no_alarm(signum, frame):
    raise AssertionError("the build waited for a stuck worker (no fallback)")


def test_a_stuck_worker_is_killed_and_its_jobs_are_done_in_the_process(monkeypatch):
    """A worker silent for the timeout is killed and the build goes on in the process, with the
    set of building it there from the start; no worker is left behind."""
    import multiprocessing as mp
    import signal

    small = FeasibleSetParams(x_range=(0.6, 1.0), y_range=(-0.3, 0.3), yaw_range_deg=(-20, 20),
                              n_x=5, n_y=5, n_yaw=2, ik_budget_s=5.0)  # fmt: skip
    body = BodySize(1.7, False)
    alone = placements._check_placements("hat", body, small, None, 1)
    monkeypatch.setattr(placements, "_thorough_chunk", _hangs_in_a_worker)
    monkeypatch.setattr(placements, "INLINE_CELLS", 1)  # every frontier round in the workers
    previous = signal.signal(signal.SIGALRM, _no_alarm)
    signal.alarm(120)  # without the fallback the build would wait for ever: fail instead
    try:
        built = placements._check_placements("hat", body, small, None, 2, worker_timeout_s=0.5)
    finally:
        signal.alarm(0)
        signal.signal(signal.SIGALRM, previous)
    np.testing.assert_array_equal(built, alone)
    assert alone.any()
    deadline = time.monotonic() + 30
    while (mp.active_children() or threading.active_count() > 1) and time.monotonic() < deadline:
        time.sleep(0.05)
    assert not mp.active_children(), "a killed worker's place was taken by a new one"
    assert threading.active_count() == 1, [t.name for t in threading.enumerate()]
