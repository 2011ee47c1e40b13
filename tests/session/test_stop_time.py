"""Stop robot between two ticks: the recorded halt, mode change and end carry the press's time."""

from __future__ import annotations

import numpy as np
import pytest

from app.clock import SimulatedClock
from app.engine import events as ev
from app.session import commands as cmd
from app.session.runner import SessionRunner

FPS = 30.0


def test_the_halt_after_stop_robot_is_recorded_at_the_press_and_its_pose(sim_world):
    runner = SessionRunner(sim_world.planner, clock=SimulatedClock(), feasible_params=sim_world.params)
    events: list = []
    runner.put(cmd.StartEpisode(profile="tall"))
    runner.step_for(1 / FPS)
    e = runner.episode
    e.sinks = (*e.sinks, events.append)
    for _ in range(int(120 * FPS)):  # until the arm moves towards its first goal
        runner.step_for(1 / FPS)
        if e.robot.is_moving(runner.clock.now()):
            break
    assert e.robot.is_moving(runner.clock.now()), "the arm never moved"
    runner.clock.advance(0.4 / FPS)  # the operator presses between two ticks
    t_press = runner.clock.now()
    runner.put(cmd.SetMode(mode="aborted", client="client-2"))  # the browser's thread
    q_press = np.asarray(e.robot.q("right", t_press))
    runner.step_for(1 / FPS)  # the next tick applies the Stop
    halts = [x for x in events if isinstance(x, ev.ExecutionHalted)]
    assert [h.why for h in halts] == ["operator_stop"], [type(x).__name__ for x in events]
    assert e.outcome == "aborted"
    assert halts[0].t == pytest.approx(t_press - e.t_start, abs=1e-9), (
        f"halt recorded at {halts[0].t:.4f} s, the press was at {t_press - e.t_start:.4f} s"
    )
    assert np.allclose(halts[0].q, q_press, atol=1e-9), "the halt's pose is the arm's at the press"
    after = events[events.index(halts[0]) - 1 :]
    assert [type(x).__name__ for x in after] == [
        "ModeChanged",
        "ExecutionHalted",
        "ScreenShown",
        "EpisodeFinished",
    ]
    assert [x.t for x in after] == pytest.approx([t_press - e.t_start] * 4, abs=1e-9), (
        "the mode change, the screen and the episode's end follow the press, not the tick after it"
    )
