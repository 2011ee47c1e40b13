"""Users and constraints in the database: round trips, audit, atomic counters, version conflicts."""

from __future__ import annotations

import subprocess
import sys
import threading

import pytest
from sqlalchemy import text
from sqlmodel import Session

from app.errors import InvalidInputError, UnknownNameError
from app.interaction.planner import expected_body, make_request
from app.learning.constraints import Constraint, ConstraintModel
from app.storage import (
    ConstraintConflictError,
    add_constraint,
    constraint_history,
    create_engine_for,
    create_user,
    delete_constraint,
    delete_user,
    edit_constraint,
    get_user,
    increment_counters,
    init_db,
    list_users,
    load_constraint_model,
    memory_engine,
    save_constraint_changes,
    start_episode,
    update_user,
)


@pytest.fixture
def session():
    with Session(memory_engine()) as s:
        yield s


@pytest.fixture
def file_engine(tmp_path):
    engine = create_engine_for(f"sqlite:///{tmp_path / 'clinic.sqlite'}")
    init_db(engine)
    return engine


@pytest.fixture(scope="module")
def learn_forwards(person_body):
    def learn_forwards(model, fraction):
        start = person_body(x=1.2)
        req = make_request("forwards", 0.4, "torso", start)
        return model.infer(req, None, expected_body(start, "forwards", 0.4 * fraction))

    return learn_forwards


# ---------------------------------------------------------------- users
def test_user_round_trip_and_lookup_errors(session):
    u = create_user(session, "ann", height_m=1.62, seated=True, notes="wheelchair")
    assert get_user(session, "ann").id == u.id == get_user(session, u.id).id
    assert (u.height_m, u.seated, u.notes) == (1.62, True, "wheelchair") and u.created is not None
    update_user(session, "ann", notes="manual chair")
    assert get_user(session, "ann").notes == "manual chair"
    create_user(session, "bob")
    assert [x.name for x in list_users(session)] == ["ann", "bob"]
    with pytest.raises(UnknownNameError, match="ann"):
        get_user(session, "carl")
    with pytest.raises(InvalidInputError, match="already exists"):
        create_user(session, "ann")
    with pytest.raises(InvalidInputError, match="height_m"):
        create_user(session, "dan", height_m=17.0)
    with pytest.raises(InvalidInputError, match="valid: name"):
        update_user(session, "ann", shoe_size=42)


def test_deleting_a_user_removes_their_constraints_and_episodes(session):
    u = create_user(session, "ann")
    add_constraint(session, u, Constraint.parse("head.x > 0.9"), who="dr_lee")
    start_episode(session, u, "hat", "paper")
    delete_user(session, "ann")
    assert list_users(session) == []
    for table in ("constraints", "constraint_edits", "episodes"):
        assert session.execute(text(f"SELECT COUNT(*) FROM {table}")).scalar() == 0


# ---------------------------------------------------------------- constraints
def test_learned_constraints_round_trip_with_audit(session, learn_forwards):
    u = create_user(session, "ann")
    model, changes = learn_forwards(ConstraintModel(), 0.5)
    stored = save_constraint_changes(session, u, changes)
    assert [c.text for c in stored] == [c.text for c in model]
    assert all(c.id is not None for c in stored)
    assert load_constraint_model(session, "ann") == stored
    model2, changes2 = learn_forwards(stored, 0.25)
    stored2 = save_constraint_changes(session, u, changes2, episode_id=None)
    head = stored2.find("head", "x")[0]
    assert head.ns == 1 and head.version == 2 and head == model2.find("head", "x")[0]
    history = constraint_history(session, head.uid)
    assert [h.who for h in history] == ["learner", "learner"]
    assert history[0].before is None and history[1].before["bound"] == pytest.approx(1.0)
    assert history[1].after["ns"] == 1 and history[1].why.startswith("updated")


def test_therapist_constraint_locked_and_audited(session):
    u = create_user(session, "ann")
    c = add_constraint(
        session, u, Constraint.parse("head.x > 0.9", source="therapist", locked=True), "dr_lee", "chair"
    )
    edited = edit_constraint(
        session, c.uid, c.version, "dr_lee", "measured again", bound=0.95, note="wheelchair"
    )
    assert (edited.bound, edited.note, edited.version) == (0.95, "wheelchair", 2)
    h = constraint_history(session, c.uid)
    assert [x.why for x in h] == ["chair", "measured again"] and h[1].before["bound"] == 0.9
    assert all(x.when is not None for x in h)
    with pytest.raises(InvalidInputError, match="valid: part"):
        edit_constraint(session, c.uid, 2, "dr_lee", "", ns=5)
    with pytest.raises(InvalidInputError):
        edit_constraint(session, c.uid, 2, "dr_lee", "", op=">=")


def test_removed_constraints_leave_the_model_but_keep_their_history(session):
    u = create_user(session, "ann")
    c = add_constraint(session, u, Constraint.parse("head.y > -0.2"), "dr_lee")
    delete_constraint(session, c.uid, c.version, "dr_lee", "was a tracking error")
    assert len(load_constraint_model(session, u)) == 0
    assert constraint_history(session, c.uid)[-1].after is None


def test_stale_version_is_a_clear_conflict(session):
    u = create_user(session, "ann")
    c = add_constraint(session, u, Constraint.parse("head.x > 0.9"), "learner")
    edit_constraint(session, c.uid, 1, "dr_lee", "tighter", bound=1.0)
    with pytest.raises(ConstraintConflictError, match="changed by someone else.*version 2, expected 1"):
        edit_constraint(session, c.uid, 1, "dr_kim", "looser", bound=0.8)
    assert load_constraint_model(session, u).by_uid(c.uid).bound == 1.0


def test_learner_bound_change_conflicts_with_a_therapist_edit(session, learn_forwards):
    u = create_user(session, "ann")
    model = save_constraint_changes(session, u, learn_forwards(ConstraintModel(), 0.5)[1])
    head = model.find("head", "x")[0]
    edit_constraint(session, head.uid, head.version, "dr_lee", "known limit", bound=0.95)
    stale_changes = learn_forwards(model, 0.25)[1]  # the learner still holds version 1
    with pytest.raises(ConstraintConflictError, match="reload"):
        save_constraint_changes(session, u, stale_changes)
    after = load_constraint_model(session, u)
    assert after.by_uid(head.uid).bound == 0.95 and after.by_uid(head.uid).ns == 0  # nothing half-written
    kept = save_constraint_changes(session, u, stale_changes, on_conflict="keep_theirs")
    assert kept.by_uid(head.uid).bound == 0.95 and kept.by_uid(head.uid).ns == 1  # their bound, our count


def test_unknown_constraint_and_bad_increments(session):
    with pytest.raises(UnknownNameError):
        increment_counters(session, "nope", ns=1)
    with pytest.raises(InvalidInputError, match=">= 0"):
        increment_counters(session, "nope", ns=-1)


# ---------------------------------------------------------------- concurrency
def test_concurrent_counter_updates_from_threads_lose_nothing(file_engine):
    with Session(file_engine) as s:
        c = add_constraint(s, create_user(s, "ann"), Constraint.parse("head.x > 0.9"), "learner")
    n_threads, n_each = 4, 40
    errors = []

    def work():
        try:
            for _ in range(n_each):
                with Session(file_engine) as s:
                    increment_counters(s, c.uid, ns=1)
                    increment_counters(s, c.uid, nf=1)
        except Exception as e:  # pragma: no cover - reported below
            errors.append(e)

    threads = [threading.Thread(target=work) for _ in range(n_threads)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert errors == []
    with Session(file_engine) as s:
        got = load_constraint_model(s, "ann").by_uid(c.uid)
    assert (got.ns, got.nf) == (n_threads * n_each, n_threads * n_each)


WORKER = """
import sys
from sqlmodel import Session
from app.storage import create_engine_for, increment_counters
engine = create_engine_for(sys.argv[1])
for _ in range(int(sys.argv[3])):
    with Session(engine) as s:
        increment_counters(s, sys.argv[2], ns=1)
"""


@pytest.mark.slow
def test_concurrent_counter_updates_from_two_processes_lose_nothing(file_engine):
    with Session(file_engine) as s:
        c = add_constraint(s, create_user(s, "ann"), Constraint.parse("head.x > 0.9"), "learner")
    url = str(file_engine.url)
    procs = [subprocess.Popen([sys.executable, "-c", WORKER, url, c.uid, "100"]) for _ in range(2)]
    assert [p.wait(timeout=120) for p in procs] == [0, 0]
    with Session(file_engine) as s:
        assert load_constraint_model(s, "ann").by_uid(c.uid).ns == 200


def test_a_lock_made_during_an_episode_keeps_the_bound_and_the_counts(session, learn_forwards):
    u = create_user(session, "ann")
    model = save_constraint_changes(session, u, learn_forwards(ConstraintModel(), 0.5)[1])
    head = model.find("head", "x")[0]
    edit_constraint(session, head.uid, head.version, "dr_lee", "keep it", locked=True)  # mid-episode
    stale = learn_forwards(model, 0.25)[1]  # the episode still holds the unlocked version 1
    for mode in ("raise", "keep_theirs"):
        stored = save_constraint_changes(session, u, stale, on_conflict=mode).by_uid(head.uid)
        assert stored.locked and stored.bound == head.bound and stored.version == 2
    assert stored.ns == 2  # both saves counted
