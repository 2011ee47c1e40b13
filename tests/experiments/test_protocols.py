"""``simulate`` with the paper's own protocols: the taught model of section 4.2, the paper's choices."""

from __future__ import annotations

import json
import os
from typing import Any, cast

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


def _fake_trial(world, spec):
    """A trial's result without running it (which process ran it, and its seed)."""
    return (os.getpid(), spec)


def test_trials_are_not_forked_beside_running_threads(monkeypatch, capsys):
    """A worker forked beside a running thread can start with a lock that thread held, and wait
    on it for ever: the trials run in the process then, in order, and it says so."""
    import multiprocessing.context as ctx
    import threading

    from app.experiments import protocols as pr

    monkeypatch.setattr(pr, "run_case", _fake_trial)
    specs = list(range(6))
    forked = pr.run_specs(cast(Any, object()), cast(Any, specs), workers=2)
    assert [s for _, s in forked] == specs
    assert {pid for pid, _ in forked} != {os.getpid()}, "no thread runs: the trials go to workers"

    def no_fork(*args, **kwargs):
        raise AssertionError("forked a pool beside a running thread")

    monkeypatch.setattr(ctx.ForkContext, "Pool", no_fork)
    stop = threading.Event()
    other = threading.Thread(target=stop.wait, name="beside", daemon=True)
    other.start()
    try:
        here = pr.run_specs(cast(Any, object()), cast(Any, specs), workers=2)
    finally:
        stop.set()
        other.join()
    assert here == [(os.getpid(), s) for s in specs]
    assert "beside" in capsys.readouterr().err
