"""``python -m app simulate``: the paper's protocols end to end, stored in a real database."""

from __future__ import annotations

import json

import pytest
from sqlmodel import Session, select

from app.cli import main
from app.storage.db import create_engine_for
from app.storage.models import EpisodeRow, EventRow, FrameChunk

pytestmark = pytest.mark.slow


def test_table1_reports_every_case_beside_the_paper_and_stores_episodes(tmp_path, capsys):
    db = tmp_path / "runs.sqlite"
    args = [
        "simulate",
        "table1",
        "--trials",
        "1",
        "--coarse",
        "--workers",
        "1",
        "--json",
        "--db",
        f"sqlite:///{db}",
    ]
    assert main(args) == 0
    out = json.loads(capsys.readouterr().out)
    assert set(out["cases"]) == {"A", "B", "C", "D"}
    for c in out["cases"].values():
        assert set(c) >= {
            "trials",
            "success_rate",
            "time_mean_s",
            "time_sd_s",
            "requests_mean",
            "requests_sd",
        }
        assert c["trials"] == 2  # one per person
    assert out["cases"]["A"]["requests_mean"] == 0
    safety = out["safety"]
    assert (safety["arm_moved_while_user_moving"], safety["collisions"], safety["episodes"]) == (0, 0, 8)
    assert out["wall_s"] > 0
    with Session(create_engine_for(f"sqlite:///{db}")) as s:
        episodes = s.exec(select(EpisodeRow)).all()
        assert len(episodes) == 8 and all(e.outcome for e in episodes)
        kinds = {r.kind for r in s.exec(select(EventRow))}
        assert {"episode_started", "goals_instantiated", "plan_attempted", "episode_finished"} <= kinds
        assert s.exec(select(FrameChunk)).first() is not None


def test_learning_writes_the_curve_and_reports_the_learned_trials(tmp_path, capsys):
    plot = tmp_path / "curve.png"
    args = ["simulate", "learning", "--trials", "1", "--coarse", "--json", "--plot", str(plot)]
    assert main([*args, "--user", "short_wheelchair_left"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["cases"]["learned"]["trials"] == 1
    assert out["learning_status"]["short_wheelchair_left"] in (
        "limits learned",
        "model converged",
        "not learned",
    )
    assert plot.stat().st_size > 1000 and plot.read_bytes()[:4] == b"\x89PNG"
    assert out["safety"]["collisions"] == 0


def test_bad_arguments_exit_2_with_a_clear_message(capsys):
    assert main(["simulate", "table1", "--trials", "0"]) == 2
    assert "--trials" in capsys.readouterr().err
    assert main(["simulate", "table1", "--user", "nobody_like_this"]) == 2
    err = capsys.readouterr().err
    assert "nobody_like_this" in err and "tall" in err  # names the valid profiles
    assert main(["simulate", "table1", "--db", "nosuchdb://x"]) == 2
    assert "database" in capsys.readouterr().err


def test_tasks_reports_every_template_for_the_person_given(capsys):
    args = ["simulate", "tasks", "--trials", "1", "--coarse", "--json", "--user", "tall"]
    assert main(args) == 0
    out = json.loads(capsys.readouterr().out)
    assert [(p["task"], p["user"]) for p in out["pairs"]] == [
        ("backpack", "tall"),
        ("hat", "tall"),
        ("jacket_sleeve", "tall"),
    ]
    for p in out["pairs"]:
        assert p["trials"] == 1 and sum(p["outcomes"].values()) == 1
        assert {"success_rate", "requests_mean", "time_mean_s", "collisions", "episodes"} <= set(p)
    assert out["safety"]["episodes"] == 3 and out["safety"]["collisions"] == 0
    # the safety monitor measured the arm's clearance every tick and slowed it near the person
    assert 0.0 < out["safety"]["min_clearance_m"] < 0.3 and out["safety"]["slowed_s"] > 0
    assert out["safety"]["protective_stops"] >= 0
    assert main(["simulate", "tasks", "--trials", "0"]) == 2
