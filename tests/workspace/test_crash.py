"""Therapists' edits are clinical records: a process killed (SIGKILL) at random moments while
editing leaves every stored change with its audit record, and none without."""

from __future__ import annotations

import random
import subprocess
import sys
import time
from pathlib import Path

import pytest
from sqlmodel import Session

from app.auth.policy import Principal
from app.auth.service import AuthService
from app.storage import audit, create_engine_for, create_user, init_db
from app.workspace.limits import PlainLimit
from app.workspace.service import Workspace

ROOT = Path(__file__).resolve().parents[2]
EDITOR = """
import sys
from app.auth.policy import Principal
from app.auth.service import AuthService
from app.storage import create_engine_for
from app.workspace.service import Workspace
engine = create_engine_for(sys.argv[1])
ws = Workspace(engine, AuthService(engine))
me = Principal("dr_lee", "therapist", "crash-test")
print("ready", flush=True)
while True:
    c = ws.constraints(me, "ann")[0].constraint
    ws.set_bound(me, c.uid, c.version, 60.0 + c.version % 50, f"edit {c.version}")
    u = ws.user(me, "ann")
    n = int(u.notes or 0)
    ws.edit_user(me, "ann", f"note {n + 1}", notes=str(n + 1))
"""


@pytest.mark.slow
def test_edits_killed_at_random_moments_keep_every_change_with_its_audit(tmp_path):
    url = f"sqlite:///{tmp_path / 'clinic.sqlite'}"
    engine = create_engine_for(url)
    init_db(engine)
    with Session(engine) as s:
        create_user(s, "ann", 1.62, True, "0")
    lee = Principal("dr_lee", "therapist")
    ws = Workspace(engine, AuthService(engine))
    ws.add_limit(lee, "ann", PlainLimit("head", "forwards", 90), "chair")
    rng = random.Random(7)
    for _ in range(4):
        p = subprocess.Popen([sys.executable, "-c", EDITOR, url], cwd=ROOT, stdout=subprocess.PIPE, text=True)
        assert p.stdout is not None and p.stdout.readline().strip() == "ready"
        time.sleep(rng.uniform(0.3, 1.5))
        p.kill()  # SIGKILL: no cleanup, possibly mid-transaction
        p.wait(timeout=30)
    c = ws.constraints(lee, "ann")[0].constraint
    edits = [r for r in ws.history(lee, "ann") if r.what != "user record"]
    assert len(edits) == c.version  # the add and one audited edit per version: none lost, none extra
    assert edits[-1].why == f"edit {c.version - 1}" and edits[-1].after.startswith(c.text)
    assert c.version > 3, "the editor never got going"
    notes = int(ws.user(lee, "ann").notes)
    with Session(engine) as s:
        user_edits = audit.events(s, actions=["user_edit"], target="user:1")
    assert len(user_edits) == notes and [e.detail for e in user_edits] == [
        f"note {i + 1}" for i in range(notes)
    ]
