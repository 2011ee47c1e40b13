"""The therapist workspace in the core: limits in plain terms, edits with reasons and versions,
refusals for operators, user records, history, CSV and the plots' data."""

from __future__ import annotations

import csv
import io
import math

import pytest
from sqlmodel import Session

from app.auth.policy import Principal
from app.auth.service import AuthService
from app.errors import InvalidInputError, PermissionDeniedError, UnknownNameError
from app.learning.constraints import Constraint, ConstraintChange
from app.storage import (
    ConstraintConflictError,
    audit,
    create_user,
    finish_episode,
    memory_engine,
    save_constraint_changes,
    start_episode,
)
from app.workspace.limits import PlainLimit, plain
from app.workspace.service import Workspace

LEE = Principal("dr_lee", "therapist", "10.0.0.7:1")
KIM = Principal("dr_kim", "therapist", "10.0.0.8:1")
OP = Principal("op", "operator", "10.0.0.9:1")


@pytest.fixture
def ws():
    engine = memory_engine()
    with Session(engine) as s:
        create_user(s, "ann", 1.62, True)
    return Workspace(engine, AuthService(engine))


def test_plain_terms_become_the_papers_constraints():
    assert PlainLimit("head", "forwards", 90).constraint().text == "head.x > 0.900"
    assert PlainLimit("torso", "backwards", 140).constraint().text == "torso.x < 1.400"
    assert PlainLimit("left_arm", "up", 150).constraint().text == "left_arm.z < 1.500"
    assert PlainLimit("right_arm", "down", 60).constraint().text == "right_arm.z > 0.600"
    assert PlainLimit("head", "left", -20).constraint().text == "head.y > -0.200"
    c = PlainLimit("torso", "turn_left", 30).constraint()
    assert (c.axis, c.op) == ("yaw", "<") and c.bound == pytest.approx(math.radians(30))
    assert plain(Constraint.parse("head.x > 0.9")) == "head cannot come closer to Baxter than 90 cm"
    assert PlainLimit("head", "forwards", 90).constraint().source == "therapist"
    with pytest.raises(UnknownNameError, match="valid: forwards, backwards"):
        PlainLimit("head", "closer", 90)
    with pytest.raises(UnknownNameError, match="body part"):
        PlainLimit("knee", "up", 50)
    with pytest.raises(InvalidInputError, match=r"x limit must be in \[-50, 300\] cm; got 900"):
        PlainLimit("head", "forwards", 900).constraint()


def test_add_edit_lock_delete_each_with_a_reason_and_audited(ws):
    c = ws.add_limit(LEE, "ann", PlainLimit("head", "forwards", 90), "wheelchair footrest", conf0=0.7)
    assert (c.text, c.conf0, c.source) == ("head.x > 0.900", 0.7, "therapist")
    row = ws.constraints(OP, "ann")[0]  # an operator reads them
    assert row.confidence == pytest.approx(0.7) and row.value == pytest.approx(90) and row.unit == "cm"
    assert row.last_who == "dr_lee" and row.plain.startswith("head cannot come closer")
    with pytest.raises(InvalidInputError, match="needs a reason"):
        ws.set_bound(LEE, c.uid, c.version, 95, "  ")
    c2 = ws.set_bound(LEE, c.uid, c.version, 95, "measured again")
    assert c2.bound == pytest.approx(0.95) and c2.version == 2
    c3 = ws.set_locked(LEE, c.uid, 2, True, "keep it while the shoulder heals")
    assert c3.locked and c3.version == 3
    ws.delete(LEE, c.uid, 3, "healed")
    assert ws.constraints(LEE, "ann") == []
    h = ws.history(LEE, "ann")
    assert [(r.who, r.why) for r in h] == [
        ("dr_lee", "wheelchair footrest"),
        ("dr_lee", "measured again"),
        ("dr_lee", "keep it while the shoulder heals"),
        ("dr_lee", "healed"),
    ]
    assert h[1].before.startswith("head.x > 0.900") and h[1].after.startswith("head.x > 0.950")
    assert "locked" in h[2].after and h[3].after == "-" and h[0].before == "-"


def test_a_stale_edit_is_refused_with_the_current_value(ws):
    c = ws.add_limit(LEE, "ann", PlainLimit("head", "forwards", 90), "chair")
    ws.set_bound(LEE, c.uid, 1, 95, "first")
    with pytest.raises(ConstraintConflictError, match=r"now head.x > 0.950") as e:
        ws.set_bound(KIM, c.uid, 1, 80, "second, on a stale view")
    assert e.value.current.bound == pytest.approx(0.95) and e.value.current.version == 2
    assert ws.constraints(LEE, "ann")[0].constraint.bound == pytest.approx(0.95)
    assert [r.who for r in ws.history(LEE, "ann")] == ["dr_lee", "dr_lee"]  # nothing of dr_kim's stored
    ws.delete(LEE, c.uid, 2, "gone")
    with pytest.raises(ConstraintConflictError, match="removed") as e:
        ws.set_locked(KIM, c.uid, 2, True, "stale")
    assert e.value.current is None


def test_operators_cannot_edit_and_the_refusal_is_audited(ws):
    c = ws.add_limit(LEE, "ann", PlainLimit("head", "forwards", 90), "chair")
    for attempt in (
        lambda: ws.set_bound(OP, c.uid, 1, 80, "try"),
        lambda: ws.add_limit(OP, "ann", PlainLimit("head", "up", 170), "try"),
        lambda: ws.delete(OP, c.uid, 1, "try"),
        lambda: ws.set_locked(OP, c.uid, 1, True, "try"),
        lambda: ws.edit_user(OP, "ann", "try", notes="x"),
        lambda: ws.history_csv(OP, "ann"),
    ):
        with pytest.raises(PermissionDeniedError, match=r"op \(operator\) may not"):
            attempt()
    with Session(ws.engine) as s:
        refused = audit.events(s, actions=["refused"])
    assert len(refused) == 6 and {e.client for e in refused} == {"10.0.0.9:1"}
    assert refused[0].target == f"constraint:{c.uid}"
    assert ws.constraints(LEE, "ann")[0].constraint.version == 1


def test_a_browser_whose_session_ended_is_refused_and_the_refusal_audited(ws):
    """The page passes its principal now: None once the session ended. Nothing is changed."""
    c = ws.add_limit(LEE, "ann", PlainLimit("head", "forwards", 90), "chair")
    for attempt in (
        lambda: ws.set_bound(None, c.uid, 1, 80, "try"),
        lambda: ws.delete(None, c.uid, 1, "try"),
        lambda: ws.add_user(None, "bob", None, False, "", "try"),
        lambda: ws.set_stillness_tolerance_mm(None, "ann", 40.0, "try"),
        lambda: ws.constraints(None, "ann"),
    ):
        with pytest.raises(PermissionDeniedError, match="log in first"):
            attempt()
    with Session(ws.engine) as s:
        refused = audit.events(s, actions=["refused"])
    assert [e.who for e in refused] == ["(not logged in)"] * 5
    assert [v.constraint.version for v in ws.constraints(LEE, "ann")] == [1]
    assert [u.name for u in ws.users(LEE)] == ["ann"]


def test_user_records_are_edited_and_deactivated_never_deleted(ws):
    u = ws.edit_user(LEE, "ann", "new chair", height_m=1.60, notes="power chair")
    assert (u.height_m, u.notes, u.active) == (1.60, "power chair", True)
    with pytest.raises(InvalidInputError, match="height_m must be in"):
        ws.edit_user(LEE, "ann", "typo", height_m=16.0)
    with pytest.raises(InvalidInputError, match="valid: name, height_m"):
        ws.edit_user(LEE, "ann", "x", shoe=42)
    ws.add_user(LEE, "bob", 1.80, False, "", "new patient")
    with pytest.raises(InvalidInputError, match="already exists"):
        ws.edit_user(LEE, "ann", "rename", name="bob")
    gone = ws.deactivate_user(LEE, "ann", "moved to another clinic")
    assert not gone.active
    assert [x.name for x in ws.users(LEE)] == ["ann", "bob"]
    assert [x.name for x in ws.users(LEE, include_inactive=False)] == ["bob"]
    h = [r for r in ws.history(LEE, "ann") if r.what == "user record"]
    assert [r.why for r in h] == ["new chair", "moved to another clinic"]
    assert h[0].before == "height_m 1.62, notes " and h[0].after == "height_m 1.6, notes power chair"
    assert h[1].after == "active False"


def test_history_csv_and_plots(ws):
    c = ws.add_limit(LEE, "ann", PlainLimit("head", "forwards", 90), "chair, with a comma")
    with Session(ws.engine) as s:
        for i, n in enumerate((4, 2, 1)):
            eid = start_episode(s, "ann", "hat", "fewest-requests").id
            now = ws.constraints(LEE, "ann")[0].constraint
            after = now.replace(ns=now.ns + (i != 1), nf=now.nf + (i == 1))
            save_constraint_changes(
                s, "ann", [ConstraintChange("confidence_changed", now, after, "stop")], episode_id=eid
            )
            finish_episode(s, eid, "done", n, 30.0)
    conf, requests = ws.plots(LEE, "ann")
    assert requests.episodes == (1, 2, 3) and requests.values == (4.0, 2.0, 1.0)
    assert [s.label for s in conf] == ["head.x >"]
    assert conf[0].values == pytest.approx((1.0, 0.5, 2 / 3))
    rows = list(csv.reader(io.StringIO(ws.history_csv(LEE, "ann"))))
    assert rows[0] == ["when", "who", "what", "before", "after", "why", "episode_id", "constraint_uid"]
    assert rows[1][1:3] == ["dr_lee", "head.x > 0.900"] and rows[1][5] == "chair, with a comma"
    assert [r[1] for r in rows[2:]] == ["learner"] * 3 and rows[2][6] == "1" and rows[1][7] == c.uid


def test_a_therapist_sets_the_stillness_tolerance_with_a_reason_an_operator_may_not(ws):
    from app.storage.user_settings import setting_history

    assert ws.stillness_tolerance_mm(LEE, "ann") is None  # the engine's default
    assert ws.set_stillness_tolerance_mm(LEE, "ann", 40, "essential tremor") == 40.0
    assert ws.stillness_tolerance_mm(OP, "ann") == 40.0  # the operator sees it
    with pytest.raises(PermissionDeniedError, match=r"op \(operator\) may not"):
        ws.set_stillness_tolerance_mm(OP, "ann", 90, "try")
    with pytest.raises(InvalidInputError, match="reason"):
        ws.set_stillness_tolerance_mm(LEE, "ann", 30, " ")
    with pytest.raises(InvalidInputError, match="10-100 mm; got 500.0 mm"):
        ws.set_stillness_tolerance_mm(LEE, "ann", 500, "typo")
    with Session(ws.engine) as s:
        h = setting_history(s, "ann")
        refused = audit.events(s, actions=["refused"])
    assert [(e.who, e.before, e.after, e.why) for e in h] == [("dr_lee", None, 0.04, "essential tremor")]
    assert len(refused) == 1 and refused[0].target == "user:ann"
    assert ws.stillness_tolerance_mm(LEE, "ann") == 40.0
