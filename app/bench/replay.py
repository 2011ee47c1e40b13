"""``python -m app bench replay``: open and seek times of a stored 10-minute episode.

The episode is a real one of the engine with the simulated person (the tall
wheelchair user with both limits, the paper's policy), 30 Hz for
``--minutes`` of simulated time: each time the arm sets off, the person is
walked to another spot at once (as the live panel's "move the person"
does), so the episode halts, re-plans, asks and learns again and again until
its time limit. It is stored in a fresh SQLite file as every episode is.

Then a fresh process (so that its memory is the replay's alone, not the
simulation's) opens it with :class:`~app.replay.loader.EpisodeReplay` and
seeks to 200 random times:

- ``open_s``: wall time of opening (events, frames, keyframe snapshots);
- ``seek_ms_p50`` / ``seek_ms_p95``: wall time of one seek (the snapshot at t
  and the skeleton frame shown);
- ``rss_mb``: the replay process's peak resident memory (VmHWM);
- ``open_cpu_s``, ``seek_cpu_ms_p95``: the same in this process's CPU time
  (the machine may be shared: wall time counts other people's work).
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

import numpy as np

from app.errors import DressingError

FPS = 30.0
PROFILE = "tall_wheelchair_left"
SEEKS = 200


def make_long_episode(
    url: str, minutes: float = 10.0, seed: int = 0, event_batch: int = 500
) -> tuple[int, dict[str, Any]]:
    """Run and store one ``minutes``-long simulated episode; (episode id, what it holds)."""
    from app.body.person import Placement
    from app.clock import SimulatedClock
    from app.engine.episode import EpisodeSettings
    from app.experiments.cli import COARSE
    from app.experiments.protocols import FAR_START
    from app.learning.constraints import ConstraintModel
    from app.session.recorder import Recorder
    from app.session.world import World, simulated_episode
    from app.simuser.profile import load_profile
    from app.storage.db import create_engine_for

    profile = load_profile(PROFILE)
    world = World(COARSE)
    recorder = Recorder(create_engine_for(url), strict=True)
    uid = recorder.user_for_profile(profile, "bench-replay")
    rec = recorder.start(uid, "hat", "paper", seed, {"bench": "replay"}, event_batch=event_batch)
    assert rec.episode_id is not None  # a strict recorder raises where it cannot start the record
    clock = SimulatedClock()
    settings = EpisodeSettings(policy="paper", seed=seed, max_duration_s=minutes * 60.0, max_rounds=10**6)
    sim = simulated_episode(
        world,
        profile,
        "hat",
        clock,
        FAR_START,
        ConstraintModel(),
        settings,
        user_name="bench-replay",
        sinks=rec.sinks,
        frame_sinks=rec.frame_sinks,
    )
    rng = np.random.default_rng(seed)
    episode, k, was_moving, nudge_at = sim.episode, 0, False, None
    while not episode.done:
        k += 1
        t = k / FPS
        clock.advance_to(t)
        episode.tick(clock.now())
        moving = sim.robot.is_moving(t)
        if moving and not was_moving:
            nudge_at = t
        was_moving = moving
        if nudge_at is not None and t >= nudge_at and moving:
            nudge_at = None
            x, y, yaw = rng.uniform(1.0, 1.4), rng.uniform(-0.3, 0.3), np.radians(rng.uniform(-20, 20))
            sim.user.set_placement(Placement(x, y, yaw))
    n_events = len(episode.events)
    rec.finish(episode.outcome or "", episode.n_requests, episode.events[-1].t, episode.changes)
    return rec.episode_id, {
        "outcome": episode.outcome,
        "events": n_events,
        "requests": episode.n_requests,
        "duration_s": round(episode.events[-1].t, 1),
    }


def measure(url: str, episode_id: int, seed: int = 0) -> dict[str, Any]:
    """Open and seek in this process (run it in a fresh one: ``rss_mb`` is this process's peak)."""
    from sqlmodel import Session

    from app.replay.loader import EpisodeReplay
    from app.storage.db import create_engine_for

    engine = create_engine_for(url)
    t0, c0 = time.perf_counter(), time.process_time()
    with Session(engine) as s:
        replay = EpisodeReplay(s, episode_id)
    open_s, open_cpu_s = time.perf_counter() - t0, time.process_time() - c0
    times = np.random.default_rng(seed).uniform(0.0, replay.duration, SEEKS)
    ms, cpu = [], []
    for t in times:
        a, c = time.perf_counter(), time.process_time()
        replay.at(float(t))
        replay.frame_at(float(t))
        ms.append((time.perf_counter() - a) * 1e3)
        cpu.append((time.process_time() - c) * 1e3)
    return {
        "open_s": round(open_s, 3),
        "seek_ms_p50": round(float(np.percentile(ms, 50)), 2),
        "seek_ms_p95": round(float(np.percentile(ms, 95)), 2),
        "rss_mb": round(_peak_rss_mb(), 1),
        "open_cpu_s": round(open_cpu_s, 3),
        "seek_cpu_ms_p95": round(float(np.percentile(cpu, 95)), 2),
        "frames": replay.n_frames,
        "keyframes": len(replay._keys),
    }


def _peak_rss_mb() -> float:
    for line in Path("/proc/self/status").read_text().splitlines():
        if line.startswith("VmHWM:"):
            return int(line.split()[1]) / 1024.0
    import resource

    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0


def main(args: argparse.Namespace) -> int:
    from app.errors import InvalidInputError

    if not 0 < args.minutes <= 60:
        raise InvalidInputError(f"--minutes must be in (0, 60]; got {args.minutes}")
    with tempfile.TemporaryDirectory(prefix="bench-replay-") as d:
        url = f"sqlite:///{Path(d) / 'replay.sqlite'}"
        w0 = time.perf_counter()
        eid, made = make_long_episode(url, args.minutes)
        made["make_s"] = round(time.perf_counter() - w0, 1)
        code = (
            f"import json; from app.bench.replay import measure; print(json.dumps(measure({url!r}, {eid})))"
        )
        out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=False)
        if out.returncode != 0:
            raise DressingError(f"the replay process failed: {out.stderr.strip()[-2000:]}")
        result = json.loads(out.stdout.strip().splitlines()[-1]) | {"episode": made}
    if args.json:
        print(json.dumps(result))
    else:
        e = result["episode"]
        print(
            f"episode: {e['duration_s']} s, {result['frames']} frames, {e['events']} events, "
            f"{e['requests']} requests, outcome {e['outcome']} (made in {e['make_s']} s)\n"
            f"open {result['open_s']:.3f} s, seek p50 {result['seek_ms_p50']:.2f} ms, "
            f"p95 {result['seek_ms_p95']:.2f} ms, peak memory {result['rss_mb']:.0f} MB"
        )
    return 0
