"""``python -m app bench feasible``: how long a new person's feasible set P takes to build.

What the operator waits through before the first episode of a body size the
cache has not seen (:func:`app.feasible.placements.feasible_set` without its
cache). The process first loads the robot model and the compiled kernels by
building one small set, as a running app has (reported as ``warmup_s``, not
counted); then each case (template x body size) is built from scratch with
the app's own settings (the full lattice), twice:

- ``wall_s`` / ``cpu_s``: as the live app builds it, which is what the operator
  waits for: in its own process, beside the app's other threads (a thread runs
  beside the build here too), so without worker processes: a fork beside
  running threads can deadlock (:class:`app.feasible.placements._Workers`).
  CPU time of this process (the machine may be shared: wall time counts other
  people's work);
- ``wall_workers_s`` / ``cpu_workers_s``: as ``simulate`` and this process alone
  build it, in the build's worker processes (CPU time of this process and its
  workers);
- ``feasible`` / ``robust``: the set's size; ``same_set``: both builds gave the
  same set, cell for cell.

The target is ``wall_s`` <= 3 s for every case (``target_s``); ``load`` is the
machine's 1-minute load average before and after.
"""

from __future__ import annotations

import argparse
import contextlib
import json
import os
import resource
import sys
import threading
import time
from collections.abc import Iterator
from typing import Any

import numpy as np

CASES = (
    ("hat", 1.70, False),
    ("hat", 1.60, True),
    ("backpack", 1.70, False),
    ("backpack", 1.60, True),
    ("jacket_sleeve", 1.85, False),
    ("jacket_sleeve", 1.70, True),
)
TARGET_S = 3.0


def _cpu() -> float:
    own, kids = resource.getrusage(resource.RUSAGE_SELF), resource.getrusage(resource.RUSAGE_CHILDREN)
    return own.ru_utime + own.ru_stime + kids.ru_utime + kids.ru_stime


@contextlib.contextmanager
def _beside_a_thread() -> Iterator[None]:
    """Another thread running, as in the live app (viser, the session runner)."""
    stop = threading.Event()
    other = threading.Thread(target=stop.wait, name="beside-the-build", daemon=True)
    other.start()
    try:
        yield
    finally:
        stop.set()
        other.join()


def measure(cases: tuple[tuple[str, float, bool], ...] = CASES) -> dict[str, Any]:
    from app.feasible.placements import BodySize, FeasibleSetParams, build_feasible_set
    from app.robot.model import default_baxter

    load0 = os.getloadavg()[0]
    t0 = time.perf_counter()
    default_baxter()
    build_feasible_set("hat", BodySize(1.7, False), FeasibleSetParams(n_x=3, n_y=3, n_yaw=3), workers=1)
    warmup = time.perf_counter() - t0
    rows: list[dict[str, Any]] = []
    for template, height, seated in cases:
        body = BodySize(height, seated)
        with _beside_a_thread():  # the live app's build
            t, c = time.perf_counter(), _cpu()
            fs = build_feasible_set(template, body)
            wall, cpu = time.perf_counter() - t, _cpu() - c
        t, c = time.perf_counter(), _cpu()
        forked = build_feasible_set(template, body)
        rows.append(
            {
                "template": template,
                "height_m": height,
                "seated": seated,
                "wall_s": round(wall, 3),
                "cpu_s": round(cpu, 3),
                "wall_workers_s": round(time.perf_counter() - t, 3),
                "cpu_workers_s": round(_cpu() - c, 3),
                "feasible": len(fs),
                "robust": int(fs.robust.sum()),
                "same_set": bool(np.array_equal(fs.feasible, forked.feasible)),
            }
        )
    walls = np.array([r["wall_s"] for r in rows])
    return {
        "cases": rows,
        "wall_s_median": round(float(np.median(walls)), 3),
        "wall_s_max": round(float(walls.max()), 3),
        "cpu_s_max": round(max(r["cpu_s"] for r in rows), 3),
        "wall_workers_s_max": round(max(r["wall_workers_s"] for r in rows), 3),
        "target_s": TARGET_S,
        "within_target": bool(walls.max() <= TARGET_S),
        "warmup_s": round(warmup, 3),
        "load": [round(load0, 2), round(os.getloadavg()[0], 2)],
    }


def main(args: argparse.Namespace) -> int:
    result = measure(CASES[:1] if args.quick else CASES)
    if args.json:
        print(json.dumps(result))
        return 0
    for r in result["cases"]:
        posture = "seated" if r["seated"] else "standing"
        print(
            f"{r['template']:14s} {r['height_m']:.2f} m {posture:8s} wall {r['wall_s']:6.2f} s"
            f"  cpu {r['cpu_s']:6.2f} s  in workers {r['wall_workers_s']:6.2f} s"
            f"  |P| {r['feasible']:5d}  robust {r['robust']:5d}{'' if r['same_set'] else '  SETS DIFFER'}"
        )
    print(
        f"wall median {result['wall_s_median']:.2f} s, max {result['wall_s_max']:.2f} s "
        f"(target {TARGET_S:.1f} s); load {result['load'][0]} -> {result['load'][1]}",
        file=sys.stdout,
    )
    return 0
