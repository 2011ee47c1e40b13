"""Bad files, arguments and names on the command line: a clear error (exit 2), never a traceback,
and never wrong without a word (a task file ignored, a port moved, two people's records merged)."""

from __future__ import annotations

import json
import math
import os
import socket
import subprocess
import sys
from pathlib import Path

import pytest
from sqlmodel import Session

from app.cli import main
from app.errors import ConfigError
from app.experiments.protocols import summarize
from app.experiments.report import table1_table
from app.experiments.trial import TrialResult
from app.jsonout import dumps
from app.learning.constraints import ConstraintModel
from app.session.recorder import Recorder
from app.simuser.profile import load_profile
from app.storage import repository as repo
from app.storage.db import memory_engine
from app.tasks.loader import TASKS_DIR

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture
def bad_files(tmp_path) -> dict[str, Path]:
    (tmp_path / "folder.toml").mkdir()
    latin1 = tmp_path / "latin1.toml"
    latin1.write_bytes('name = "Jos\xe9"\n'.encode("latin-1"))
    return {"folder": tmp_path / "folder.toml", "plain folder": tmp_path, "latin-1": latin1}


def _exit2(capsys, argv: list[str], *says: str) -> str:
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert "Traceback" not in err and err.startswith("error: ")
    for s in says:
        assert s in err, err
    return err


@pytest.mark.parametrize("kind", ["folder", "plain folder", "latin-1"])
def test_a_folder_or_a_non_utf8_file_as_profile_template_or_camera_is_a_clear_error(capsys, bad_files, kind):
    f = str(bad_files[kind])
    says = "folder" if "folder" in kind else "not UTF-8"
    _exit2(capsys, ["simulate", "table1", "--user", f], f, says)
    _exit2(capsys, ["run", "--task", f, "--headless-seconds", "1"], f, says)
    recording = bad_files["latin-1"]
    _exit2(capsys, ["vision", "analyze", str(recording), "--camera", f], f, says)


@pytest.mark.parametrize("command", [["simulate", "table1"], ["run"], ["bench", "planning"]])
@pytest.mark.parametrize("seed", ["-1", "2.5", str(2**32)])
def test_a_bad_seed_is_refused_with_the_valid_range(capsys, command, seed):
    with pytest.raises(SystemExit) as e:
        main([*command, "--seed", seed])
    assert e.value.code == 2
    err = capsys.readouterr().err
    assert "--seed" in err and (">= 0" in err or "[0, " in err)


def test_plot_into_a_missing_folder_fails_before_the_run(capsys, tmp_path):
    missing = tmp_path / "no" / "such" / "curve.png"
    _exit2(capsys, ["simulate", "learning", "--plot", str(missing)], "does not exist")
    _exit2(capsys, ["simulate", "learning", "--plot", str(tmp_path / "curve.pdf")], ".png")
    _exit2(capsys, ["simulate", "table1", "--plot", str(tmp_path / "c.png")], "learning")


def test_a_case_without_success_is_null_in_json_and_a_dash_in_the_table():
    def failed(seed: int) -> TrialResult:  # a real result (a stand-in falls behind its fields)
        return TrialResult("A", "tall", seed, "no_placement", 30.0, 2, 0, 0, (), ConstraintModel())

    case = summarize([failed(0), failed(1)])
    assert case["trials"] == 2 and case["success_rate"] == 0.0 and case["discarded_draws"] == 0
    assert case["time_mean_s"] is None
    text = json.dumps(case, allow_nan=False)  # valid JSON: no NaN
    assert json.loads(text)["time_mean_s"] is None
    out = {"cases": {"A": case}, "safety": {"episodes": 2, "arm_moved_while_user_moving": 0, "collisions": 0}}
    assert "A" in table1_table(out | {"policy": "paper", "wall_s": 1.0})
    assert dumps({"a": math.nan, "b": [math.inf, 1.5]}) == '{"a": null, "b": [null, 1.5]}'


def test_a_taken_port_is_an_error_not_a_silent_move():
    with socket.socket() as taken:
        taken.bind(("127.0.0.1", 0))
        taken.listen()
        port = taken.getsockname()[1]
        cmd = [
            sys.executable,
            "-m",
            "app",
            "run",
            "--port",
            str(port),
            "--headless-seconds",
            "1",
            "--screen-port",
            "0",
        ]
        out = subprocess.run(cmd, cwd=ROOT, env=os.environ, capture_output=True, text=True, timeout=120)
    assert out.returncode == 2, out.stdout + out.stderr
    assert f"--port {port}" in out.stderr and "taken" in out.stderr and "Traceback" not in out.stderr
    assert "Dressing assistant: http://" not in out.stdout


def test_viser_moving_to_another_port_is_caught_too():
    from app.errors import InvalidInputError
    from app.ui.run import start_server

    first = start_server("127.0.0.1", 0)
    try:
        with pytest.raises(InvalidInputError, match="taken"):
            start_server("127.0.0.1", first.get_port())
    finally:
        first.stop()


def test_run_task_path_builds_the_feasible_set_from_that_file(tmp_path, monkeypatch):
    from app.feasible.placements import BodySize
    from app.session import world as world_module

    mine = tmp_path / "hat.toml"  # the same name as the shipped template, other goals
    mine.write_text((TASKS_DIR / "hat.toml").read_text().replace("[[goals]]", "# mine\n[[goals]]"))
    asked: list[str] = []
    monkeypatch.setattr(world_module, "feasible_set", lambda template, *a, **k: asked.append(template))
    world = world_module.World(planner=object())
    assert world.load_task(str(mine)).name == "hat"
    world.feasible_sets("hat", BodySize.binned(1.83, False))  # the engine asks by name
    assert asked == [str(mine)]


# ------------------------------------------------------------------ one name, two bodies
def test_a_profile_whose_name_is_stored_for_another_body_is_refused_never_merged(tmp_path):
    engine = memory_engine()
    tall = load_profile("tall")
    store = Recorder(engine, strict=True)
    uid = store.user_for_profile(tall, "sim-tall")
    assert store.user_for_profile(tall, "sim-tall") == uid  # the same body: the same person
    other = tmp_path / "tall.toml"
    other.write_text(
        (ROOT / "models/users/tall.toml").read_text().replace("height_m = 1.83", "height_m = 1.55")
    )
    impostor = load_profile(other)
    with pytest.raises(repo.UserConflictError, match=r"'sim-tall' \(id \d+\) is stored with another body"):
        store.user_for_profile(impostor, "sim-tall")
    with Session(engine) as s:
        assert [u.height_m for u in repo.list_users(s)] == [1.83]


def test_the_live_app_records_nothing_for_a_conflicting_profile_and_says_why(tmp_path):
    storage = Recorder(f"sqlite:///{tmp_path / 'live.sqlite'}")
    assert storage.user_for_profile(load_profile("tall")) is not None
    seated = load_profile("tall_wheelchair")
    impostor = type(seated)(**{**seated.__dict__, "name": "tall"})
    assert storage.user_for_profile(impostor) is None
    assert "'tall'" in storage.warning and "another body" in storage.warning


def test_contradictory_limits_are_refused(tmp_path):
    f = tmp_path / "p.toml"
    f.write_text('name = "p"\nheight_m = 1.7\nlimits = ["head.x > 0.9", "torso.y < 0.1", "head.x < 0.5"]\n')
    with pytest.raises(ConfigError, match=r"'head.x > 0.9' and 'head.x < 0.5' contradict"):
        load_profile(f)
    f.write_text('name = "p"\nheight_m = 1.7\nlimits = ["head.x > 0.5", "head.x < 0.9"]\n')
    assert len(load_profile(f).limits) == 2


@pytest.mark.parametrize("text", ["[" * 100_000 + "]" * 100_000, '{"n": 1' + "0" * 5000 + "}"])
def test_an_episode_import_nested_too_deep_or_with_a_huge_number_is_a_clear_error(tmp_path, text):
    from app.storage.episode_io import read_json

    f = tmp_path / "export.json"
    f.write_text(text)
    with pytest.raises(ConfigError, match="not readable JSON"):
        read_json(f)


def test_sigterm_ends_a_command_as_ctrl_c_does_and_the_callers_handler_is_back_after(monkeypatch):
    """A test (or a program) that calls main keeps its own SIGTERM handler, whatever the command did."""
    import signal

    import app.bench.ui

    def callers(signum, frame) -> None:
        raise AssertionError("the caller's handler ran while the command ran")

    def killed(args) -> int:
        os.kill(os.getpid(), signal.SIGTERM)  # as `kill` or systemd would
        return 0

    def broken(args) -> int:
        raise RuntimeError("a bug in the command")

    previous = signal.signal(signal.SIGTERM, callers)
    try:
        monkeypatch.setattr(app.bench.ui, "main", killed)
        assert main(["bench", "ui"]) == 130, "SIGTERM ends the command as Ctrl-C does"
        assert signal.getsignal(signal.SIGTERM) is callers, "and the caller's handler is back"
        monkeypatch.setattr(app.bench.ui, "main", broken)
        with pytest.raises(RuntimeError, match="a bug"):
            main(["bench", "ui"])
        assert signal.getsignal(signal.SIGTERM) is callers, "back after a command that raised, too"
    finally:
        signal.signal(signal.SIGTERM, previous)


@pytest.mark.parametrize(
    "argv, says",
    [
        (["replay", "--port", "99999"], ("--port", "[0, 65535]")),  # viser's thread once hung on it
        (["run", "--port", "0", "--screen-port", "70000"], ("--screen-port", "[0, 65535]")),
    ],
)
def test_a_port_out_of_range_is_a_clear_error_before_anything_listens(capsys, argv, says):
    _exit2(capsys, [*argv, "--headless-seconds", "1"], *says)


def test_a_database_url_that_cannot_work_stops_run_before_it_starts_and_names_the_valid_forms(
    capsys, tmp_path
):
    """Else every episode of the run would go unrecorded for a typo in --db."""
    valid = "postgresql+psycopg2://user:password@host/dbname"
    in_the_way = tmp_path / "a file"
    in_the_way.write_text("not a folder")
    for url in ("db/dressing.sqlite", "mysql://me:secret@host/db", f"sqlite:///{in_the_way}/x.sqlite"):
        err = _exit2(capsys, ["run", "--db", url, "--headless-seconds", "1"])
        assert "secret" not in err, "the password is not printed"
        assert valid in err or "cannot create the folder" in err, err
    _exit2(capsys, ["episodes", "list", "--db", "mysql://me@host/db"], "driver is not installed", valid)


def test_a_postgresql_url_without_a_driver_uses_the_installed_one():
    from app.storage.db import create_engine_for

    engine = create_engine_for("postgresql://me@127.0.0.1:1/db")
    assert engine.url.drivername == "postgresql+psycopg2", "not psycopg 3, which is not installed"


@pytest.mark.parametrize(
    "argv, says",
    [
        (["bench", "ui", "--seconds", "-1"], "--seconds must be > 0"),  # it ran, then raised ValueError
        (["bench", "ui", "--episodes", "-2"], "--episodes must be >= 1"),  # it waited for ever
        (["bench", "stillness", "--seeds", "0"], "--seeds must be >= 1"),  # a table of dashes
    ],
)
def test_a_benchmark_with_a_count_or_time_it_cannot_use_stops_before_it_starts(capsys, argv, says):
    _exit2(capsys, argv, says)


def test_an_unknown_name_in_an_empty_database_says_there_is_none_yet(capsys, tmp_path):
    db = f"sqlite:///{tmp_path / 'empty.sqlite'}"
    err = _exit2(capsys, ["episodes", "list", "--user", "nobody", "--db", db], "unknown user 'nobody'")
    assert "(valid: none yet)" in err, err
    says = "unknown account 'nobody' (valid: none yet)"
    _exit2(capsys, ["accounts", "disable", "nobody", "--db", db], says)
