"""A live session recording episodes of one simulated profile, one after another until killed.

``python -m tests.support.live_session URL PROFILE`` (the crash tests run it): the
session runner with the recorder on ``URL`` and the test's coarse P; prints
"recording" once an episode row exists (its events and frames are being written).
"""

from __future__ import annotations

import sys


def main(url: str, profile: str) -> None:
    from app.clock import SimulatedClock
    from app.session.commands import StartEpisode
    from app.session.recorder import Recorder
    from app.session.runner import SessionRunner
    from tests.support.sim import TEST_PARAMS, sim_world

    runner = SessionRunner(
        sim_world().planner, clock=SimulatedClock(), recorder=Recorder(url), feasible_params=TEST_PARAMS
    )
    said = False
    while True:  # episodes one after another until killed
        runner.put(StartEpisode(profile=profile))
        runner.step_for(1 / 30)
        if not said and runner.episode_id is not None:
            print("recording", flush=True)
            said = True
        runner.run_until_done(120)


if __name__ == "__main__":
    main(sys.argv[1], sys.argv[2])
