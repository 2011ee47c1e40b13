"""The live view's episode runner, without a browser: episodes on a fast simulated clock, stored."""

from __future__ import annotations

import os
import socket
import subprocess
import sys
from pathlib import Path

import pytest
from _sim import TEST_PARAMS, sim_world
from sqlmodel import Session

from app.clock import SimulatedClock
from app.engine import events as ev
from app.storage import episodes as ep_store
from app.storage.db import create_engine_for
from app.ui.live import EpisodeRunner, MovePerson, SetMode, StartEpisode, StepOnce
from app.ui.live_store import LiveStorage
from app.ui.live_text import constraints_markdown, describe_event, status_markdown

ROOT = Path(__file__).resolve().parents[1]


def _runner(storage: LiveStorage | None = None) -> EpisodeRunner:
    world = sim_world()  # also points DRESSING_CACHE_DIR at a temp dir (coarse sets, built once)
    return EpisodeRunner(world.planner, clock=SimulatedClock(), storage=storage, feasible_params=TEST_PARAMS)


def _url(tmp_path: Path) -> str:
    return f"sqlite:///{tmp_path / 'live.sqlite'}"


@pytest.mark.slow
def test_a_hat_episode_from_far_away_asks_once_succeeds_and_is_stored(tmp_path):
    runner = _runner(LiveStorage(_url(tmp_path)))
    runner.put(StartEpisode("tall", "fewest-requests"))
    assert runner.run_until_done(300) == "success"
    s = runner.state
    assert s.requests >= 1, "starting at x = 1.35 m, Baxter must ask the person to come closer"
    assert s.screen == "All done, thank you!" and not s.running and s.outcome == "success"
    assert s.storage_warning == "" and s.episode_id is not None
    with Session(create_engine_for(_url(tmp_path))) as session:
        record = ep_store.load_episode(session, s.episode_id)
    assert record.episode.outcome == "success" and record.episode.n_requests == s.requests
    kinds = [e.kind for e in record.events]
    assert kinds[0] == "episode_started" and kinds[-1] == "episode_finished"
    assert "request_shown" in kinds and "execution_started" in kinds
    assert len(record.frames) > 100, "the tracked skeleton is recorded"


def test_step_mode_runs_exactly_one_phase_per_step():
    runner = _runner()
    runner.put(StartEpisode("tall", "fewest-requests"))
    runner.put(SetMode("step"))
    runner.step_for(10.0)  # still by now (the noise floor takes 8 s), but nothing runs without a step
    assert runner.state.phase == "wait_still" and runner.state.mode == "step"
    runner.put(StepOnce())
    runner.step_for(2.0)
    assert runner.state.phase == "instantiate"
    runner.put(StepOnce())
    runner.step_for(2.0)
    assert runner.state.phase == "plan"
    assert runner.state.goals, "instantiating the template made the goals the view draws"


def test_stop_robot_aborts_the_episode_and_the_record_says_so(tmp_path):
    runner = _runner(LiveStorage(_url(tmp_path)))
    runner.put(StartEpisode("tall", "paper"))
    runner.step_for(3.0)
    assert runner.state.running
    runner.put(SetMode("aborted"))
    runner.step_for(0.1)
    s = runner.state
    assert s.outcome == "aborted" and not s.running and s.phase == "done"
    assert "finished: aborted" in s.events[-1]
    with Session(create_engine_for(_url(tmp_path))) as session:
        assert ep_store.get_episode(session, s.episode_id).outcome == "aborted"
    runner.put(SetMode("auto"))  # commands after the end change nothing
    runner.step_for(0.1)
    assert runner.state.outcome == "aborted"


def test_a_broken_database_is_a_warning_and_the_episode_still_runs(tmp_path):
    (tmp_path / "taken").write_text("a file, not a folder")
    storage = LiveStorage(f"sqlite:///{tmp_path / 'taken' / 'live.sqlite'}")
    assert not storage.available and "not being recorded" in storage.warning
    runner = _runner(storage)
    runner.put(StartEpisode("tall", "fewest-requests"))
    runner.step_for(10.0)
    s = runner.state
    assert s.running and s.phase != "wait_still" and s.episode_id is None
    assert "Storage" in status_markdown(s)


def test_a_bad_profile_or_placement_is_shown_not_raised():
    runner = _runner()
    runner.put(StartEpisode("nobody", "fewest-requests"))
    runner.step_for(0.1)
    assert "nobody" in runner.state.status and "tall" in runner.state.status
    runner.put(StartEpisode("tall", "fewest-requests"))
    runner.put(MovePerson(1.2, 0.1, 0.0))  # a valid move: applied
    runner.step_for(3.0)
    assert abs(runner.state.joints[:, 0].mean() - 1.2) < 0.2  # the tracked person followed


def test_panel_texts_name_events_constraints_and_status():
    from app.learning.constraints import Constraint

    line = describe_event(ev.RequestShown(3.25, "A1.8", text="Please move 50 cm towards me", index=1, of=2))
    assert line.startswith("  3.2 s") and "A1.8" in line and '"Please move 50 cm towards me"' in line
    c = Constraint("head", "x", ">", 0.9, ns=3, nf=1)
    assert "head.x > 0.900" in constraints_markdown((c,)) and "conf 0.75" in constraints_markdown((c,))
    assert constraints_markdown(()) == "none learned yet"


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@pytest.mark.slow
def test_headless_live_view_runs_then_exits_zero(tmp_path):
    sim_world()  # the coarse feasible sets land in the cache dir the app is given
    env = {**os.environ, "DRESSING_CACHE_DIR": os.environ["DRESSING_CACHE_DIR"]}
    cmd = [sys.executable, "-m", "app", "run", "--headless-seconds", "5", "--port", str(_free_port())]
    cmd += ["--coarse", "--db", _url(tmp_path)]
    out = subprocess.run(cmd, cwd=ROOT, env=env, capture_output=True, text=True, timeout=240)
    assert out.returncode == 0, out.stdout + out.stderr
    assert "Dressing assistant: http://" in out.stdout
    assert "Traceback" not in out.stdout + out.stderr
