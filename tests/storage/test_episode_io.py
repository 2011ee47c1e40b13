"""JSON export and import of episodes: an equal episode in another database; bad files rejected."""

from __future__ import annotations

import json

import numpy as np
import pytest
from sqlmodel import Session, select

from app.cli import main
from app.errors import ConfigError
from app.learning.constraints import Constraint
from app.storage import add_constraint, create_engine_for, init_db, load_constraint_model, memory_engine
from app.storage.episode_io import export_episode, import_episode, read_json, write_json
from app.storage.frames import read_frames
from app.storage.models import EpisodeRow
from app.storage.repository import create_user

pytestmark = pytest.mark.slow


@pytest.fixture(scope="module")
def source(store_trial):
    """A database with a therapist's limit and then a real episode that learned four constraints."""
    engine = memory_engine()
    with Session(engine) as s:
        u = create_user(s, "ann", 1.83, seated=True)
        add_constraint(
            s, u, Constraint("head", "x", ">", 0.9, source="therapist", locked=True), "dr_lee", "clinic"
        )
    eid = store_trial(engine, user="ann")
    return engine, eid


def _without_ids(doc: dict) -> dict:
    doc = json.loads(json.dumps(doc))
    doc["episode"].pop("id")
    return doc


def test_export_holds_events_frames_user_and_constraints_at_start_and_end(source):
    engine, eid = source
    with Session(engine) as s:
        doc = export_episode(s, eid)
    assert doc["format"] == "dressing-episode" and doc["user"]["name"] == "ann" and doc["user"]["seated"]
    kinds = [e["kind"] for e in doc["events"]]
    assert kinds[0] == "episode_started" and kinds[-1] == "episode_finished"
    assert [e["seq"] for e in doc["events"]] == list(range(len(kinds)))
    assert len(doc["frames"]) > 300 and len(doc["frames"][0]["joints"]) == 15
    assert [c["part"] + c["axis"] for c in doc["constraints_start"]] == ["headx"]  # the therapist's only
    learned = {c["part"] + "." + c["axis"] for c in doc["constraints_end"] if c["source"] == "learned"}
    assert learned == {"head.y", "torso.y", "left_arm.y", "right_arm.y"}  # what the episode learned


def test_import_into_another_database_gives_an_equal_episode(source, tmp_path):
    engine, eid = source
    with Session(engine) as s:
        doc = export_episode(s, eid)
        frames = read_frames(s, eid)
    path = tmp_path / "ep.json"
    write_json(doc, path)
    other = create_engine_for(f"sqlite:///{tmp_path / 'other.sqlite'}")
    init_db(other)
    with Session(other) as s:
        new = import_episode(s, read_json(path), str(path))
        again = export_episode(s, new)
        got = read_frames(s, new)
        assert len(load_constraint_model(s, "ann").constraints) == 0  # the target's own model untouched
    assert _without_ids(again) == _without_ids(doc)
    assert len(got) == len(frames)
    for a, b in zip(frames, got, strict=True):
        assert a.t == pytest.approx(b.t, abs=1e-6) and np.array_equal(a.joints, b.joints, equal_nan=True)
        assert np.array_equal(a.confidence, b.confidence)


def test_import_attaches_to_an_existing_user_of_that_name(source):
    engine, eid = source
    with Session(engine) as s:
        doc = export_episode(s, eid)
    target = memory_engine()
    with Session(target) as s:
        ann = create_user(s, "ann", 1.83, seated=True)
        new = import_episode(s, doc)
        assert s.get(EpisodeRow, new).user_id == ann.id


def _broken(doc: dict, path: tuple, value) -> dict:
    d = json.loads(json.dumps(doc))
    node = d
    for k in path[:-1]:
        node = node[k]
    node[path[-1]] = value
    return d


@pytest.mark.parametrize(
    "path, value, field",
    [
        (("format",), "rosbag", "format"),
        (("version",), 9, "version"),
        (("episode", "source"), "webcam", "episode.source"),
        (("episode", "started"), "yesterday", "episode.started"),
        (("user", "name"), "", "user.name"),
        (("events", 3, "kind"), "teleported", "events[3].kind"),
        (("events", 2, "seq"), 0, "events[2].seq"),
        (("events", 1, "t"), None, "events[1].t"),
        (("frames", 5, "joints"), [[0, 0, 0]] * 14, "frames[5].joints"),
        (("frames", 5, "confidence"), [2.0] * 15, "frames[5].confidence"),
        (("frames", 5, "frame"), "kinect", "frames[5].frame"),
    ],
)
def test_a_bad_document_is_rejected_naming_the_field_and_nothing_is_written(source, path, value, field):
    engine, eid = source
    with Session(engine) as s:
        doc = export_episode(s, eid)
    target = memory_engine()
    with Session(target) as s, pytest.raises(ConfigError, match=field.replace("[", r"\[")):
        import_episode(s, _broken(doc, path, value), "ep.json")
    with Session(target) as s:
        assert s.exec(select(EpisodeRow)).all() == []


def test_frames_going_back_in_time_are_rejected(source):
    engine, eid = source
    with Session(engine) as s:
        doc = export_episode(s, eid)
    doc["frames"][10]["t"] = doc["frames"][9]["t"] - 1.0
    with Session(memory_engine()) as s, pytest.raises(Exception, match="back in time"):
        import_episode(s, doc)


def test_cli_import_of_a_bad_file_exits_2_with_the_reason(tmp_path, capsys):
    db = f"sqlite:///{tmp_path / 'd.sqlite'}"
    (tmp_path / "junk.json").write_text("{not json")
    (tmp_path / "list.json").write_text("[1, 2]")
    assert main(["episodes", "import", str(tmp_path / "junk.json"), "--db", db]) == 2
    assert "not JSON" in capsys.readouterr().err
    assert main(["episodes", "import", str(tmp_path / "list.json"), "--db", db]) == 2
    assert "must be an object" in capsys.readouterr().err
    assert main(["episodes", "import", str(tmp_path / "missing.json"), "--db", db]) == 2
    assert "cannot read" in capsys.readouterr().err


def test_cli_export_and_import_round_trip(source, tmp_path, capsys, store_trial):
    engine, eid = source
    db1 = f"sqlite:///{tmp_path / 'one.sqlite'}"
    e1 = create_engine_for(db1)
    init_db(e1)
    store_trial(e1)
    out = tmp_path / "ep.json"
    assert main(["episodes", "export", "1", "--format", "json", "-o", str(out), "--db", db1]) == 0
    db2 = f"sqlite:///{tmp_path / 'two.sqlite'}"
    assert main(["episodes", "import", str(out), "--db", db2]) == 0
    assert "as episode 1" in capsys.readouterr().out
    assert main(["episodes", "export", "7", "-o", str(out), "--db", db2]) == 2
    assert "unknown episode 7 (valid: 1)" in capsys.readouterr().err
