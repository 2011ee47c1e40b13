"""Command line: ``python -m app --help`` lists the commands.

Each command's implementation lives in its own module and is imported only
when that command runs, so ``--help`` stays fast and one broken optional part
cannot stop the others.
"""

from __future__ import annotations

import argparse
import importlib
import sys

from app.auth.cli import add_parser as _add_accounts
from app.errors import DressingError


def _add_run(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("run", help="start the app (simulated user and Baxter by default)")
    p.add_argument("--host", default="127.0.0.1", help="address the web UI listens on")
    p.add_argument("--port", type=int, default=8080, help="port of the web UI")
    p.add_argument("--task", default="hat", help="dressing task template under models/tasks/")
    p.add_argument("--seed", type=int, default=0, help="seed of the simulated user and planner")
    p.add_argument(
        "--headless-seconds",
        type=float,
        default=None,
        metavar="N",
        help="run N seconds, then exit 0 (for tests; default: until Ctrl-C)",
    )
    p.add_argument("--db", default=None, help="database URL of the episodes (default: db/dressing.sqlite)")
    p.add_argument(
        "--coarse",
        action="store_true",
        help="a coarse lattice of candidate placements (10 cm, 15 deg) for quick runs",
    )
    p.set_defaults(_impl="app.ui.run:main")


def _add_bench(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("bench", help="fixed, seeded benchmarks")
    bsub = p.add_subparsers(dest="suite", required=True)
    b = bsub.add_parser("planning", help="IK, RRT-Connect, simplification and end-to-end times")
    b.add_argument("--json", action="store_true", help="print one JSON object")
    b.add_argument("--seed", type=int, default=1)
    b.add_argument("--quick", action="store_true", help="a small subset, for smoke tests")
    b.add_argument(
        "--padding-voxels", type=int, default=None, help="grid padding of the planner's checks (default 1)"
    )
    b.set_defaults(_impl="app.bench.planning:main")
    v = bsub.add_parser("vision", help="per-frame pipeline and occupancy-grid times")
    v.add_argument("--json", action="store_true", help="print one JSON object")
    v.add_argument("--quick", action="store_true", help="a small subset, for smoke tests")
    v.set_defaults(_impl="app.bench.vision:main")


def _add_vision(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("vision", help="skeleton analysis")
    vsub = p.add_subparsers(dest="vision_cmd", required=True)
    a = vsub.add_parser("analyze", help="stopped/moving segments of a recorded skeleton file")
    a.add_argument("file")
    a.add_argument(
        "--format",
        choices=["jsonl", "kinect2-csv"],
        default=None,
        help="file format (default: from the file name)",
    )
    a.add_argument(
        "--frame",
        choices=["camera", "world"],
        default="world",
        help="frame of the reported positions",
    )
    a.add_argument("--gamma", type=float, default=None, help="stop time window gamma [s]")
    a.add_argument("--epsilon", type=float, default=None, help="stop threshold epsilon [m]")
    a.add_argument("--json", action="store_true", help="print one JSON object")
    a.add_argument(
        "--camera", default=None, help="camera model TOML (default: models/camera/kinect_head.toml)"
    )
    a.set_defaults(_impl="app.vision.analyze:main")


def _add_simulate(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("simulate", help="re-run the paper's experiments with the simulated user")
    p.add_argument("protocol", choices=["table1", "learning"])
    p.add_argument("--trials", type=int, default=None, help="trials per case (default 40 / 5)")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--policy", choices=["paper", "fewest-requests"], default="fewest-requests")
    p.add_argument("--user", default=None, help="a user profile TOML instead of the paper's two")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.add_argument("--plot", default=None, help="write the learning curve to this PNG")
    p.add_argument(
        "--db",
        default=None,
        help="database URL to store the episodes in (default: an in-memory SQLite database)",
    )
    p.add_argument("--workers", type=int, default=2, help="processes running trials in parallel (table1)")
    p.add_argument(
        "--coarse",
        action="store_true",
        help="a coarse lattice of candidate placements (10 cm, 15 deg) for quick runs",
    )
    p.set_defaults(_impl="app.experiments.cli:main")


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="python -m app",
        description="Personalized robot-assisted dressing with Baxter (Klee et al. 2015).",
    )
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    for add in (_add_run, _add_bench, _add_vision, _add_simulate, _add_accounts):
        add(sub)
    return parser


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    module_name, func_name = args._impl.split(":")
    try:
        func = getattr(importlib.import_module(module_name), func_name)
        return int(func(args) or 0)
    except DressingError as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        return 130
    except BrokenPipeError:  # output piped into e.g. `head`, which closed early
        import os

        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 0
