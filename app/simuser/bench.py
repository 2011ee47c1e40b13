"""Per-frame cost of the simulated user: ``python -m app.simuser.bench [--seconds S] [--json]``.

Drives a user on a simulated clock at the engine's 30 Hz tick (one frame per
call) for a few scenarios and prints the CPU time (``time.process_time``,
less sensitive than wall time to other processes on the machine) per frame:

- ``static``: the person stands still, frames only;
- ``robot``: plus ``robot_state`` every tick (fidgets, line-of-sight test);
- ``episode``: plus a request every 8 s, the robot moving 40 % of the time
  and ``ground_truth()`` every tick while it moves (as the batch audit does);
- ``episode_world``: the same through the ``world_frames_until`` fast path.
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from app import jsonout
from app.clock import SimulatedClock
from app.requests import RepositioningRequest
from app.simuser.profile import load_profile
from app.simuser.user import SimulatedUser
from app.vision.camera import CameraModel

_REQUESTS = (
    RepositioningRequest("forwards", 0.3, "torso", (), "Please come 0.3 m closer"),
    RepositioningRequest("up", 0.2, "right_arm", (), "Please raise your right arm"),
    RepositioningRequest("turn_left", 0.3, "torso", (), "Please turn a little to your left"),
    RepositioningRequest("backwards", 0.3, "torso", (), "Please step back 0.3 m"),
)


def run(
    scenario: str, seconds: float, profile: str = "tall_wheelchair_left", camera: CameraModel | None = None
) -> float:
    """CPU microseconds per frame of one scenario."""
    if camera is None:
        from app.vision.camera import load_camera

        camera = load_camera()
    clock = SimulatedClock()
    user = SimulatedUser(load_profile(profile), camera, seed=1, clock=clock)
    points = np.array([[0.8, -0.3, 1.2], [0.9, -0.2, 1.3]])
    episode = scenario.startswith("episode")
    emit = user.world_frames_until if scenario == "episode_world" else user.frames_until
    frames, t0 = 0, time.process_time()
    for k in range(1, int(seconds * 30) + 1):
        t = clock.advance_to(k / 30)
        if episode and k % 240 == 1:
            user.show_request(_REQUESTS[(k // 240) % len(_REQUESTS)])
        if scenario != "static":
            user.robot_state(episode and (t % 10.0) > 6.0, points)
        frames += len(emit(t))
        if episode and (t % 10.0) > 6.0:  # the batch audit reads the truth while the robot moves
            user.ground_truth()
    return (time.process_time() - t0) * 1e6 / max(frames, 1)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m app.simuser.bench", description=__doc__.splitlines()[0])
    ap.add_argument("--seconds", type=float, default=120.0, help="simulated seconds per scenario")
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args(argv)
    result = {s: round(run(s, args.seconds), 1) for s in ("static", "robot", "episode", "episode_world")}
    if args.json:
        print(jsonout.dumps({"us_per_frame": result, "simulated_s": args.seconds}))
    else:
        for s, us in result.items():
            print(f"{s:14s} {us:7.1f} us/frame (CPU)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
