"""``python -m app bench ros``: latencies through a real rosmaster on 127.0.0.1.

Starts its own master (free port), the Baxter stand-in (:mod:`app.ros.standin`,
100 Hz, its own process) and a ``/tf`` replay of the shared Kinect recording as
an OpenNI tracker (:mod:`app.ros.tf_replay`, its own process); this process is
the app's node. Wall-clock times (the latency *is* wall time), so the
machine's load is printed beside them.

- ``command_echo_ms``: a position command on ``/robot/limb/right/joint_command``
  (a 5 mrad step of w2, less than one tick's travel) until a
  ``/robot/joint_states`` message shows the arm there. It includes the wait
  for the stand-in's next 100 Hz tick (0-10 ms), as Baxter's own would.
- ``tf_arrival_ms``: the stamp of an OpenNI frame's last joint transform until
  :class:`~app.ros.tracker.OpenNiTfSource` has the whole frame.
- ``tf_to_engine_ms``: the same stamp until the engine takes the frame at its
  next 30 Hz tick (adds 0-33 ms of waiting for the tick; the bench's ticks
  wander in phase against the tracker's so that every wait is sampled).

Commands and ticks are spaced at random phases for the same reason.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np

from app.errors import InvalidInputError

RECORDING = Path("/work/shared/data/kinect2/joints.csv")
ROOT = Path(__file__).resolve().parents[2]


def _stats(xs_s: list[float]) -> dict[str, Any]:
    a = np.array(xs_s) * 1e3
    if len(a) == 0:
        return {"n": 0}
    median, p95 = float(np.median(a)), float(np.percentile(a, 95))
    return {"n": len(a), "median": median, "p95": p95, "max": float(a.max())}


def _spawn(*args: str) -> subprocess.Popen[bytes]:
    env = {**os.environ, "PYTHONPATH": str(ROOT), "ROS_IP": "127.0.0.1"}
    return subprocess.Popen([sys.executable, *args], cwd=ROOT, env=env, start_new_session=True)


def stop_process(p: subprocess.Popen[bytes]) -> None:
    """End a started helper process: TERM, then KILL after 5 s."""
    if p.poll() is None:
        p.terminate()
        try:
            p.wait(5)
        except subprocess.TimeoutExpired:
            p.kill()
            p.wait(5)


def command_echo(n: int) -> list[float]:
    from app.ros.baxter import JointStates, Limb, RobotEnable

    joints, limb, enable = JointStates(), Limb("right"), RobotEnable()
    enable.enable(20.0)
    deadline = time.monotonic() + 20
    while joints.arm("right") is None or limb._pub.get_num_connections() == 0:
        if time.monotonic() > deadline:
            raise InvalidInputError("the stand-in did not come up")
        time.sleep(0.02)
    q0 = joints.arm("right")
    assert q0 is not None
    rng = np.random.default_rng(0)
    out: list[float] = []
    for k in range(n):
        target = q0.copy()
        target[6] = q0[6] + (0.005 if k % 2 == 0 else 0.0)  # back and forth by 5 mrad
        seq0 = joints.latest.seq if joints.latest else 0
        t_send = time.monotonic()
        limb.command_positions(target)
        while time.monotonic() - t_send < 1.0:
            s = joints.latest
            if s is not None and s.seq > seq0 and abs(s.positions["right_w2"] - target[6]) < 1e-9:
                out.append(s.t_received - t_send)
                break
            time.sleep(0.0002)
        time.sleep(0.03 + float(rng.uniform(0, 0.01)))  # any phase of the stand-in's 10 ms tick
    return out


def tf_latency(n: int) -> tuple[list[float], list[float]]:
    from app.clock import WallClock
    from app.ros.tracker import OpenNiTfSource

    clock = WallClock()
    src = OpenNiTfSource(clock.now)
    arrival: list[float] = []
    engine: list[float] = []
    due = clock.now()
    deadline = time.monotonic() + 60
    rng = np.random.default_rng(0)
    while len(engine) < n and time.monotonic() < deadline:
        # 30 Hz on average, at every phase against the tracker's own 30 Hz (a fixed phase would
        # measure one point of the 0-33 ms wait for the tick)
        due = max(due + float(rng.uniform(0.5, 1.5)) / 30, clock.now())
        clock.sleep_until(due)
        now = clock.now()
        for item in src.poll():
            assert isinstance(item.raw, dict) and item.t_received is not None  # the tracker's own frames
            arrival.append(item.t_received - item.raw["t"])
            engine.append(now - item.raw["t"])
    src.close()
    return arrival, engine


def run(quick: bool = False) -> dict[str, Any]:
    from app.ros.install import require_ros
    from app.ros.master import LocalMaster
    from app.ros.settings import RosSettings, init_node

    require_ros()
    n = 30 if quick else 300
    with LocalMaster() as master:
        procs = [_spawn("-m", "app.ros.standin", "--master", master.uri)]
        if RECORDING.exists():
            procs.append(_spawn("-m", "app.ros.tf_replay", "--master", master.uri, str(RECORDING), "--loop"))
        try:
            init_node(RosSettings(master.uri, "127.0.0.1", node_name="dressing_bench"))
            echo = command_echo(n)
            arrival, engine = tf_latency(n) if RECORDING.exists() else ([], [])
        finally:
            for p in procs:
                stop_process(p)
    return {
        "command_echo_ms": _stats(echo),
        "tf_arrival_ms": _stats(arrival),
        "tf_to_engine_ms": _stats(engine),
        "load_average": list(os.getloadavg()),
        "cpus": os.cpu_count(),
    }


def main(args: argparse.Namespace) -> int:
    r = run(getattr(args, "quick", False))
    if getattr(args, "json", False):
        print(json.dumps(r))
    else:
        for key in ("command_echo_ms", "tf_arrival_ms", "tf_to_engine_ms"):
            s = r[key]
            if s["n"]:
                m, p95, top = s["median"], s["p95"], s["max"]
                print(f"{key:18s} median {m:6.2f}  p95 {p95:6.2f}  max {top:6.1f}  (n {s['n']})")
        print(f"load average {r['load_average'][0]:.2f} on {r['cpus']} CPUs")
    sys.stdout.flush()
    os._exit(0)  # rospy's shutdown would wait for its threads; the master is already gone
