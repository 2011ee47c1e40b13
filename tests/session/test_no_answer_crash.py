"""A person who never answers, recorded live and killed at random moments (app/engine/no_answer.py).

The engine learns nothing from one round the person never began to answer, and
the limit where they stand when the same move goes unanswered in a second round:
the record must hold no limit but those, each recorded as learned from "no move
seen, asked in two rounds" (a kill just after one is learned; later episodes end at once),
whether an episode ended (``no_response`` or ``no_placement``, its outcome and
explanation stored) or was cut off by the kill (marked interrupted by the next
start), and every record must load and replay to its stored outcome.
"""

from __future__ import annotations

import random
import time
from pathlib import Path

import pytest
from sqlmodel import Session, select

from app.engine.vocabulary import INTERRUPTED
from app.replay.loader import EpisodeReplay
from app.snapshot import final_snapshot, record_items, stored_events
from app.storage import episodes as ep_store
from app.storage.db import create_engine_for
from app.storage.models import ConstraintRow, EpisodeRow, row_id
from tests.session.conftest import live_session, wait_for_event

ROOT = Path(__file__).resolve().parents[2]


@pytest.mark.slow
def test_a_killed_session_of_a_person_who_never_answers_records_only_limits_asked_in_two_rounds(tmp_path):
    profile = tmp_path / "never_answers.toml"
    tall = ROOT / "models" / "users" / "tall.toml"
    profile.write_text(f'extends = "{tall}"\nname = "never_answers"\ncompliance = 0.0\n', encoding="utf-8")
    url = f"sqlite:///{tmp_path / 'crash.sqlite'}"
    rng = random.Random(12)
    for kind in ("constraint_changed", "episode_finished", "episode_finished"):  # kills around each
        with live_session(url, str(profile)) as proc:
            wait_for_event(url, kind, proc)
            time.sleep(rng.uniform(0.0, 2.0))
    with Session(create_engine_for(url)) as session:
        rows = session.exec(select(EpisodeRow)).all()
        ended = ("no_response", "no_placement")
        assert any(r.outcome in ended for r in rows), "an episode ended before a kill"
        assert any(r.outcome == INTERRUPTED for r in rows), "a cut-off episode, marked by the next start"
        learned: set[str] = set()
        for row in rows:
            record = ep_store.load_episode(session, row_id(row))
            events = stored_events(record.events)
            checks = [e for e in events if e.kind == "expectation_checked"]
            assert all(not c.answered and not c.met for c in checks)
            changes = [e for e in events if e.kind == "constraint_changed"]
            assert all("no move seen, asked in two rounds" in c.reason for c in changes), "one round: nothing"
            assert not changes or len(checks) >= 2
            learned |= {(c.after or {}).get("uid", "") for c in changes}
            if row.outcome == "no_response":
                (end,) = [e for e in events if e.kind == "episode_finished"]
                assert "did not move at all" in end.message and len(checks) == 2
            if not record.events:
                continue
            s = final_snapshot(record_items(events, record.frames))
            assert s.started and s.user == "never_answers"
            if row.outcome is not None:
                replay = EpisodeReplay(session, row_id(row))
                ends = [e.outcome for e in events if e.kind == "episode_finished"]  # killed after the
                # events' flush, before the outcome's write (an episode of 1.7 s): the events' end
                want = ends[0] if row.outcome == INTERRUPTED and ends else row.outcome
                assert replay.at(replay.duration).outcome == want
        stored = {c.uid for c in session.exec(select(ConstraintRow)).all()}
        assert stored <= learned, "no limit but those learned from the same move in two rounds"
