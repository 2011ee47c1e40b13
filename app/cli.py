"""Command line: ``python -m app --help`` lists the commands.

Each command's implementation lives in its own module and is imported only
when that command runs, so ``--help`` stays fast and one broken optional part
cannot stop the others.
"""

from __future__ import annotations

import argparse
import importlib
import os
import signal
import sys
from collections.abc import Callable
from types import FrameType

from app.auth.cli import add_parser as _add_accounts
from app.errors import DressingError
from app.experiments.options import add_protocol_arguments


def _seed(text: str) -> int:
    """A seed for numpy's generators: an integer 0 .. 2**32 - 1."""
    try:
        seed = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"must be an integer >= 0; got {text!r}") from None
    if not 0 <= seed < 2**32:
        raise argparse.ArgumentTypeError(f"must be an integer in [0, {2**32 - 1}]; got {seed}")
    return seed


def _add_run(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    p = sub.add_parser("run", help="start the app (simulated user and Baxter by default)")
    p.add_argument("--host", default="127.0.0.1", help="address the web UI listens on")
    p.add_argument("--port", type=int, default=8080, help="port of the web UI")
    p.add_argument("--task", default="hat", help="dressing task template under models/tasks/")
    p.add_argument("--seed", type=_seed, default=0, help="seed of the simulated user and planner")
    p.add_argument(
        "--headless-seconds",
        type=float,
        default=None,
        metavar="N",
        help="run N seconds, then exit 0 (for tests; default: until Ctrl-C)",
    )
    p.add_argument("--db", default=None, help="database URL of the episodes (default: db/dressing.sqlite)")
    p.add_argument(
        "--screen-port", type=int, default=8090, help="port of the person's screen page (0: any free port)"
    )
    p.add_argument("--profile", default="tall", help="the simulated person's profile under models/users/")
    p.add_argument(
        "--source",
        "--tracker",
        default="simulated",
        help="person source: simulated[:PROFILE], ros (OpenNI on /tf), udp:PORT, websocket:PORT (ws:PORT) "
        "or recording:PATH (file:PATH; jsonl or csv)",
    )
    _add_coarse(p)
    _add_hardware_options(p)
    p.set_defaults(_impl="app.ui.run:main")


def _add_coarse(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "--coarse",
        action="store_true",
        help="a coarse lattice of candidate placements (10 cm, 15 deg) for quick runs",
    )


def _add_hardware_options(p: argparse.ArgumentParser) -> None:
    p.add_argument("--robot", choices=["sim", "ros"], default="sim", help="a simulated Baxter or a real one")
    p.add_argument("--ros-master-uri", default=None, help="default: $ROS_MASTER_URI, else localhost")
    p.add_argument("--ros-ip", default=None, help="this machine's address for ROS (default: $ROS_IP)")
    p.add_argument("--camera", default=None, help="camera TOML (default: models/camera/kinect_head.toml)")


def _add_bench(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    p = sub.add_parser("bench", help="fixed, seeded benchmarks")
    bsub = p.add_subparsers(dest="suite", required=True)
    b = bsub.add_parser("planning", help="IK, RRT-Connect, simplification and end-to-end times")
    b.add_argument("--json", action="store_true", help="print one JSON object")
    b.add_argument("--seed", type=_seed, default=1)
    b.add_argument("--quick", action="store_true", help="a small subset, for smoke tests")
    b.add_argument(
        "--padding-voxels", type=int, default=None, help="grid padding of the planner's checks (default 1)"
    )
    b.add_argument(
        "--set", choices=["standard", "hard"], default="standard", help="hard: the straight segment collides"
    )
    b.set_defaults(_impl="app.bench.planning:main")
    v = bsub.add_parser("vision", help="per-frame pipeline and occupancy-grid times")
    v.add_argument("--json", action="store_true", help="print one JSON object")
    v.add_argument("--quick", action="store_true", help="a small subset, for smoke tests")
    v.set_defaults(_impl="app.bench.vision:main")
    r = bsub.add_parser("ros", help="command echo and /tf latencies through a real rosmaster")
    r.add_argument("--json", action="store_true", help="print one JSON object")
    r.add_argument("--quick", action="store_true", help="30 samples instead of 300")
    r.set_defaults(_impl="app.bench.ros:main")
    s = bsub.add_parser("stillness", help="halt latency after a move and false moves under tracker noise")
    s.add_argument("--json", action="store_true", help="print one JSON object")
    s.add_argument("--quick", action="store_true", help="a small subset, for smoke tests")
    s.add_argument("--seeds", type=int, default=20, help="moves per kind and noise level")
    s.add_argument("--write-profiles", metavar="DIR", help="write the noisy table1 profiles and exit")
    s.set_defaults(_impl="app.bench.stillness:main")
    s = bsub.add_parser("screen", help="prompt -> person's screen page latency, in Chromium")
    s.add_argument("--json", action="store_true", help="print one JSON object")
    s.add_argument("--prompts", type=int, default=40, help="prompts to publish (default 40)")
    s.set_defaults(_impl="app.bench.screen:main")
    u = bsub.add_parser(
        "ui", help="the operator console live: ticks/s with 0, 1, 5 clients, bytes, page load, memory"
    )
    u.add_argument("--json", action="store_true", help="print one JSON object")
    u.add_argument("--seconds", type=float, default=10.0, help="measuring time per client count [s]")
    u.add_argument("--episodes", type=int, default=10, help="episodes run for the memory figure")
    u.set_defaults(_impl="app.bench.ui:main")
    r = bsub.add_parser("replay", help="open and seek times of a stored 10-minute episode")
    r.add_argument("--json", action="store_true", help="print one JSON object")
    r.add_argument("--minutes", type=float, default=10.0, help="length of the episode made (default 10)")
    r.set_defaults(_impl="app.bench.replay:main")
    f = bsub.add_parser("feasible", help="a new person's feasible set P: build times without the cache")
    f.add_argument("--json", action="store_true", help="print one JSON object")
    f.add_argument("--quick", action="store_true", help="one case instead of six")
    f.set_defaults(_impl="app.bench.feasible:main")


def _add_vision(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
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
    a.add_argument("--epsilon", type=float, default=None, help="stop threshold epsilon [m], used as given")
    a.add_argument("--json", action="store_true", help="print one JSON object")
    a.add_argument(
        "--camera",
        default=None,
        help="camera: a name under models/camera (kinect_v2, kinect_head) or a TOML file "
        "(default: kinect_v2 for kinect2-csv, else kinect_head); frames are checked against its depth range",
    )
    a.set_defaults(_impl="app.vision.analyze:main")


def _add_simulate(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    p = sub.add_parser("simulate", help="re-run the paper's experiments with the simulated user")
    p.add_argument("protocol", choices=["table1", "learning", "tasks"])
    p.add_argument("--trials", type=int, default=None, help="trials per case (default 40 / 5 / 3)")
    p.add_argument("--seed", type=_seed, default=0)
    p.add_argument(
        "--policy", choices=["paper", "fewest-requests"], default=None, help="default fewest-requests"
    )
    p.add_argument("--user", default=None, help="a user profile TOML instead of the paper's two")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.add_argument("--plot", default=None, help="write the learning curve to this PNG")
    p.add_argument(
        "--db",
        default=None,
        help="database URL to store the episodes in (default: an in-memory SQLite database)",
    )
    p.add_argument("--workers", type=int, default=2, help="processes running trials in parallel (table1)")
    _add_coarse(p)
    add_protocol_arguments(p)
    p.set_defaults(_impl="app.experiments.cli:main")


def _add_episodes(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    from app.replay.cli import add_parser

    add_parser(sub)  # episodes list|show|export|import, and replay (the browser's own server)


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="python -m app",
        description="Personalized robot-assisted dressing with Baxter (Klee et al. 2015).",
    )
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    for add in (_add_run, _add_bench, _add_vision, _add_simulate, _add_episodes, _add_accounts):
        add(sub)
    return parser


def _sigterm_like_ctrl_c() -> signal.Handlers | Callable[[int, FrameType | None], object] | int | None:
    """SIGTERM (``kill``, systemd, ``docker stop``) ends a command as Ctrl-C does: records closed.

    Returns the handler it replaced (``main`` puts it back when the command ends)."""
    main_pid = os.getpid()

    def handler(signum: int, frame: object) -> None:
        if os.getpid() != main_pid:  # a forked worker inherited this: die as SIGTERM means
            signal.signal(signum, signal.SIG_DFL)
            os.kill(os.getpid(), signum)
        raise KeyboardInterrupt

    return signal.signal(signal.SIGTERM, handler)


def main(argv: list[str] | None = None) -> int:
    """Run one command: its exit code (2 for bad input, 130 for Ctrl-C or SIGTERM).

    SIGTERM acts as Ctrl-C only while the command runs: the caller's handler is back after it
    (a test or a program that calls ``main`` keeps its own)."""
    args = build_parser().parse_args(argv)
    previous = _sigterm_like_ctrl_c()
    try:
        return _run(args)
    finally:
        if previous is not None:  # None: set outside Python, which cannot be put back
            signal.signal(signal.SIGTERM, previous)


def _run(args: argparse.Namespace) -> int:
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
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 0
