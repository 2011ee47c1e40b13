"""``simulate`` with the paper's own protocols: the taught model of section 4.2, the paper's choices."""

from __future__ import annotations

import json

import pytest
from sqlmodel import Session, select

from app.cli import main
from app.storage import repository as repo
from app.storage.db import create_engine_for
from app.storage.models import ConstraintEdit

pytestmark = pytest.mark.slow


def test_taught_learning_starts_from_the_persons_true_limits_and_runs_only_the_trials(tmp_path, capsys):
    db = f"sqlite:///{tmp_path / 'taught.sqlite'}"
    args = ["simulate", "learning", "--taught", "--trials", "2", "--coarse", "--json", "--db", db]
    assert main([*args, "--user", "short_wheelchair_left", "--policy", "paper"]) == 0
    out = json.loads(capsys.readouterr().out)
    name = "short_wheelchair_left"
    assert out["taught"] is True and out["learning_episodes"][name] == 0
    assert out["learning_status"][name] == "taught a perfect model"
    assert len(out["curves"][name]) == 2 and out["cases"]["learned"]["trials"] == 2  # no learning episodes
    assert out["safety"]["collisions"] == 0
    with Session(create_engine_for(db)) as s:
        model = repo.load_constraint_model(s, f"sim-taught-{name}")
        taught = {(c.part, c.axis, c.op, round(c.bound, 3)) for c in model if c.note.startswith("taught")}
        assert taught == {("head", "x", ">", 0.9), ("head", "y", ">", -0.2)}
        whos = {e.who for e in s.exec(select(ConstraintEdit))}
        assert "simulation: taught (section 4.2)" in whos


def test_taught_is_refused_for_table1_and_a_bad_plan_time_names_the_valid_ones(capsys):
    assert main(["simulate", "table1", "--taught"]) == 2
    assert "learning" in capsys.readouterr().err
    assert main(["simulate", "table1", "--plan-time", "later"]) == 2
    assert "none, measured or a number" in capsys.readouterr().err
