"""The per-user stillness tolerance: stored with the user, audited, and safe through a SIGKILL."""

from __future__ import annotations

import os
import random
import signal
import subprocess
import sys
from typing import Any, cast

import pytest
from sqlalchemy import text
from sqlmodel import Session

from app.errors import InvalidInputError, UnknownNameError
from app.storage import create_engine_for, create_user, delete_user, init_db, memory_engine
from app.storage.user_settings import set_stillness_tolerance, setting_history, stillness_tolerance


@pytest.fixture
def engine():
    return memory_engine()


def test_a_therapists_tolerance_is_stored_with_the_user_and_audited(engine):
    with Session(engine) as s:
        u = create_user(s, "ann", 1.6, seated=True)
        assert stillness_tolerance(s, u) is None  # the engine's default
        set_stillness_tolerance(s, u, 0.04, who="dr_lee", why="essential tremor")
        set_stillness_tolerance(s, "ann", None, who="dr_lee", why="tremor treated: back to the default")
        set_stillness_tolerance(s, u.id, 0.03, who="dr_kim", why="on a noisy day")
    with Session(engine) as s:
        assert stillness_tolerance(s, "ann") == pytest.approx(0.03)
        h = setting_history(s, "ann")
    assert [(e.who, e.before, e.after) for e in h] == [
        ("dr_lee", None, 0.04),
        ("dr_lee", 0.04, None),
        ("dr_kim", None, 0.03),
    ]
    assert h[0].why == "essential tremor" and h[0].setting == "stillness_tolerance_m"
    assert h[0].when is not None


def test_a_bad_tolerance_is_refused_and_changes_nothing(engine):
    with Session(engine) as s:
        u = create_user(s, "bob")
        for bad in (0.001, 0.5, float("nan"), "25 mm", True):
            with pytest.raises(InvalidInputError, match="stillness tolerance"):
                set_stillness_tolerance(s, u, cast(Any, bad), who="dr_lee", why="")
        with pytest.raises(InvalidInputError, match="who"):
            set_stillness_tolerance(s, u, 0.03, who=" ", why="")
        with pytest.raises(UnknownNameError, match="bob"):
            set_stillness_tolerance(s, "nobody", 0.03, who="dr_lee", why="")
        assert stillness_tolerance(s, u) is None and setting_history(s, u) == []
        delete_user(s, u)  # the audit goes with the user (cascade)


WRITER = """
import sys
from sqlmodel import Session
from app.storage import create_engine_for, create_user
from app.storage.user_settings import set_stillness_tolerance
engine = create_engine_for(sys.argv[1])
with Session(engine) as s:
    u = create_user(s, "ann") if sys.argv[2] == "new" else None
with Session(engine) as s:
    i = int(sys.argv[3])
    while True:
        set_stillness_tolerance(s, "ann", 0.02 + (i % 60) / 1000, who=f"w{i}", why="x" * 100)
        print(i, flush=True)  # after the commit: the value and its audit row are stored
        i += 1
"""


def test_killed_writers_lose_no_audit_row_and_never_the_file(tmp_path):
    url = f"sqlite:///{tmp_path / 'settings.sqlite'}"
    init_db(create_engine_for(url))
    rng = random.Random(16)
    done = 0
    for run in range(4):  # SIGKILL at a random moment of the update loop, four times
        proc = subprocess.Popen(
            [sys.executable, "-c", WRITER, url, "new" if run == 0 else "old", str(done)],
            stdout=subprocess.PIPE,
            text=True,
            start_new_session=True,
        )
        stop_after = rng.randint(20, 120)
        try:
            assert proc.stdout is not None
            for line in proc.stdout:
                done = int(line) + 1
                if done % 1000 >= stop_after % 1000 and rng.random() < 0.3:
                    break
            os.kill(proc.pid, signal.SIGKILL)
        finally:
            proc.kill()
            proc.wait(timeout=30)
        assert proc.returncode == -signal.SIGKILL
        engine = create_engine_for(url)
        with engine.connect() as c:
            assert c.execute(text("PRAGMA integrity_check")).scalar() == "ok"
        with Session(engine) as s:
            h = setting_history(s, "ann")
            now = stillness_tolerance(s, "ann")
        engine.dispose()
        assert len(h) >= done  # every update reported committed has its audit row
        done = len(h)  # an update committed just before the kill, unreported, is kept too
        assert [int(e.who[1:]) for e in h] == list(range(len(h)))  # in order, none lost or doubled
        assert all(a.after == b.before for a, b in zip(h, h[1:], strict=False))  # an unbroken chain
        assert now == h[-1].after  # the stored value is the last audited one: both or neither
