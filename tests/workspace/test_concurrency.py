"""Two therapists editing one constraint at once, in two processes on one database:
one edit wins, the other is refused with the current value, and no Ns/Nf count is lost."""

from __future__ import annotations

import multiprocessing as mp
import os

import pytest
from sqlalchemy import text
from sqlmodel import Session

from app.auth.policy import Principal
from app.auth.service import AuthService
from app.storage import create_engine_for, create_user, init_db
from app.workspace.limits import PlainLimit
from app.workspace.service import Workspace
from tests.support.edit_race import edit_in_rounds

ROUNDS = 12
PG = os.environ.get("DRESSING_TEST_POSTGRES_URL")


@pytest.fixture(params=["sqlite", "postgresql"])
def url(request, tmp_path):
    if request.param == "sqlite":
        yield f"sqlite:///{tmp_path / 'clinic.sqlite'}"
        return
    if not PG:
        pytest.skip("set DRESSING_TEST_POSTGRES_URL to test against PostgreSQL")
    engine = create_engine_for(PG)
    with engine.begin() as c:
        c.execute(text("DROP SCHEMA public CASCADE"))
        c.execute(text("CREATE SCHEMA public"))
    engine.dispose()
    yield PG


@pytest.mark.slow
def test_two_processes_edit_one_constraint_one_wins_each_round_and_no_count_is_lost(url):
    engine = create_engine_for(url)
    init_db(engine)
    with Session(engine) as s:
        create_user(s, "ann", 1.62, True)
    ws = Workspace(engine, AuthService(engine))
    c = ws.add_limit(Principal("dr_lee", "therapist"), "ann", PlainLimit("head", "forwards", 90), "chair")
    ctx = mp.get_context("spawn")
    barrier, results = ctx.Barrier(2), ctx.Queue()
    procs = [
        ctx.Process(target=edit_in_rounds, args=(url, name, off, ROUNDS, barrier, results))
        for name, off in (("dr_a", 0.25), ("dr_b", 0.75))
    ]
    for p in procs:
        p.start()
    got = dict(results.get(timeout=240) for _ in procs)
    for p in procs:
        p.join(timeout=60)
        assert p.exitcode == 0
    for r in range(ROUNDS):
        (_, oa, ba, va), (_, ob, bb, vb) = got["dr_a"][r], got["dr_b"][r]
        assert sorted((oa, ob)) == ["refused", "won"], (r, got)
        assert (ba, va) == (bb, vb) == (ba, 2 + r)  # the refused one was shown the winner's value
    final = ws.constraints(Principal("dr_lee", "therapist"), "ann")[0].constraint
    winners = [o for r in range(ROUNDS) for o in (got["dr_a"][r], got["dr_b"][r]) if o[1] == "won"]
    assert final.version == 1 + ROUNDS and final.bound == winners[-1][2]
    assert (final.ns, final.nf) == (2 * ROUNDS, 0)  # every stop counted, by both processes
    history = ws.history(Principal("dr_lee", "therapist"), "ann", people_only=True)
    assert len(history) == 1 + ROUNDS  # the add and one edit per round: no refused edit stored
    assert c.uid == final.uid
    engine.dispose()
