"""The live session runner, without a browser: episodes on a fast simulated clock, stored, controlled."""

from __future__ import annotations

import socket
import subprocess
import sys
from pathlib import Path

import pytest
from sqlmodel import Session

from app.clock import SimulatedClock
from app.engine import events as ev
from app.session.commands import MovePerson, SetMode, StartEpisode, StepOnce, TakeControl
from app.session.recorder import Recorder
from app.session.runner import SessionRunner
from app.snapshot import Snapshot
from app.storage import episodes as ep_store
from app.storage.db import create_engine_for
from app.ui.widgets.text import constraints_markdown, describe_event, status_markdown

ROOT = Path(__file__).resolve().parents[2]


@pytest.fixture(scope="module")
def _runner(sim_world):
    def _runner(recorder: Recorder | None = None) -> SessionRunner:
        world = sim_world  # coarse sets, built once in the run's cache dir
        return SessionRunner(
            world.planner, clock=SimulatedClock(), recorder=recorder, feasible_params=sim_world.params
        )

    return _runner


def _url(tmp_path: Path) -> str:
    return f"sqlite:///{tmp_path / 'live.sqlite'}"


@pytest.mark.slow
def test_a_hat_episode_from_far_away_asks_once_succeeds_and_is_stored(tmp_path, _runner):
    runner = _runner(Recorder(_url(tmp_path)))
    runner.put(StartEpisode(profile="tall"))
    assert runner.run_until_done(300) == "success"
    st = runner.state
    s = st.snapshot
    assert s.requests >= 1, "starting at x = 1.35 m, Baxter must ask the person to come closer"
    assert s.screen.text == "All done, thank you!" and not st.running and s.outcome == "success"
    s = st
    assert s.storage_warning == "" and s.episode_id is not None
    with Session(create_engine_for(_url(tmp_path))) as session:
        record = ep_store.load_episode(session, s.episode_id)
    assert record.episode.outcome == "success" and record.episode.n_requests == s.snapshot.requests
    kinds = [e.kind for e in record.events]
    assert kinds[0] == "episode_started" and kinds[-1] == "episode_finished"
    assert "request_shown" in kinds and "execution_started" in kinds
    assert len(record.frames) > 100, "the tracked skeleton is recorded"


def test_step_mode_runs_exactly_one_phase_per_step(_runner):
    runner = _runner()
    runner.put(StartEpisode(profile="tall"))
    runner.put(SetMode(mode="step"))
    runner.step_for(10.0)  # still by now (the noise floor takes 8 s), but nothing runs without a step
    s = runner.state.snapshot
    assert s.phase == "wait_still" and s.mode == "step"
    runner.put(StepOnce())
    runner.step_for(2.0)
    assert runner.state.snapshot.phase == "instantiate" and runner.state.snapshot.line == "A1.3"
    runner.put(StepOnce())
    runner.step_for(2.0)
    s = runner.state.snapshot
    assert s.phase == "plan" and s.line == "A2.3", "the highlighted line moved to Algorithm 2"
    assert s.goals and s.grid is not None, "instantiating the template made the goals and grid drawn"


def test_stop_robot_aborts_the_episode_and_the_record_says_so(tmp_path, _runner):
    runner = _runner(Recorder(_url(tmp_path)))
    runner.put(StartEpisode(profile="tall", policy="paper"))
    runner.step_for(3.0)
    assert runner.state.running
    runner.put(SetMode(mode="aborted"))
    runner.step_for(0.1)
    s = runner.state
    assert s.snapshot.outcome == "aborted" and not s.running and s.snapshot.phase == "done"
    assert "finished: aborted" in describe_event(s.snapshot.recent[-1])
    with Session(create_engine_for(_url(tmp_path))) as session:
        assert ep_store.get_episode(session, s.episode_id).outcome == "aborted"
    runner.put(SetMode(mode="auto"))  # commands after the end change nothing
    runner.step_for(0.1)
    assert runner.state.snapshot.outcome == "aborted"


def test_a_broken_database_is_a_warning_and_the_episode_still_runs(tmp_path, _runner):
    (tmp_path / "taken").write_text("a file, not a folder")
    storage = Recorder(f"sqlite:///{tmp_path / 'taken' / 'live.sqlite'}")
    assert not storage.available and "not being recorded" in storage.warning
    runner = _runner(storage)
    runner.put(StartEpisode(profile="tall"))
    runner.step_for(10.0)
    s = runner.state
    assert s.running and s.snapshot.phase != "wait_still" and s.episode_id is None
    assert "Storage" in status_markdown(s)


def test_a_bad_profile_or_placement_is_shown_not_raised(_runner):
    runner = _runner()
    runner.put(StartEpisode(profile="nobody"))
    runner.step_for(0.1)
    assert "nobody" in runner.state.status and "tall" in runner.state.status
    runner.put(StartEpisode(profile="tall"))
    runner.put(MovePerson(x=1.2, y=0.1, yaw=0.0))  # a valid move: applied
    runner.step_for(3.0)
    assert abs(runner.state.snapshot.skeleton[:, 0].mean() - 1.2) < 0.2  # the tracked person followed
    assert any("nobody" in n.text for n in runner.state.notices), "the error is a notification too"


def test_panel_texts_name_events_constraints_and_status():
    from app.learning.constraints import Constraint

    line = describe_event(ev.RequestShown(3.25, "A1.8", text="Please move 50 cm towards me", index=1, of=2))
    assert line.startswith("  3.2 s") and "A1.8" in line and '"Please move 50 cm towards me"' in line
    c = Constraint("head", "x", ">", 0.9, ns=3, nf=1)
    snap = Snapshot(constraints=(c,))
    assert "head.x > 0.900" in constraints_markdown(snap) and "conf 0.75" in constraints_markdown(snap)
    assert "active" in constraints_markdown(Snapshot(constraints=(c,), active=frozenset({c.uid})))
    assert "ignored this round" in constraints_markdown(Snapshot(constraints=(c,), active=frozenset()))
    assert constraints_markdown(Snapshot()) == "none learned yet"


def test_only_the_console_in_control_runs_episodes_but_every_one_can_stop_the_robot(_runner):
    runner = _runner()
    runner.put(StartEpisode(profile="tall", client="a"))  # the first to press takes control
    runner.step_for(2.0)
    assert runner.state.controller == "a" and runner.state.running
    runner.put(SetMode(mode="paused", client="b"))
    runner.step_for(0.1)
    assert runner.state.snapshot.mode == "auto", "a console without control cannot pause"
    assert "Take control" in runner.state.notices[-1].text
    runner.put(TakeControl(client="b"))
    runner.put(SetMode(mode="paused", client="b"))
    runner.step_for(0.1)
    assert runner.state.controller == "b" and runner.state.snapshot.mode == "paused"
    runner.put(SetMode(mode="aborted", client="a"))  # Stop robot: from any console
    runner.step_for(1 / 30)
    assert runner.state.snapshot.outcome == "aborted", "stopped within one tick"


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@pytest.mark.slow
def test_headless_live_view_runs_then_exits_zero(tmp_path, sim_world):
    # sim_world: the coarse feasible sets are built in the run's cache dir, which the app is given
    cmd = [sys.executable, "-m", "app", "run", "--headless-seconds", "5", "--port", str(_free_port())]
    cmd += ["--coarse", "--db", _url(tmp_path), "--screen-port", "0"]
    out = subprocess.run(cmd, cwd=ROOT, capture_output=True, text=True, timeout=240)
    assert out.returncode == 0, out.stdout + out.stderr
    assert "Dressing assistant: http://" in out.stdout
    assert "Traceback" not in out.stdout + out.stderr
