"""The live recorder killed at random moments: what was committed stays readable and replays."""

from __future__ import annotations

import random
import time

import pytest
from sqlmodel import Session, select

from app.engine import events as ev
from app.replay.loader import EpisodeReplay
from app.snapshot import ARMS, Snapshot, final_snapshot, record_items, reduce, stored_events
from app.storage import episodes as ep_store
from app.storage.db import create_engine_for
from app.storage.models import EpisodeRow, row_id
from tests.session.conftest import live_session, wait_for_event


@pytest.mark.slow
def test_a_killed_live_session_leaves_episodes_that_load_and_replay(tmp_path):
    url = f"sqlite:///{tmp_path / 'crash.sqlite'}"
    rng = random.Random(9)
    for i in range(2):
        with live_session(url, "short_wheelchair") as proc:
            if i == 0:  # the first kill comes while the safety monitor's speed changes are being written
                wait_for_event(url, "speed_scaled", proc)
            time.sleep(rng.uniform(0.5, 5.0))  # mid-episode: events, frames and learning being written
    scaled = 0
    with Session(create_engine_for(url)) as session:
        episodes = session.exec(select(EpisodeRow)).all()
        assert episodes, "something was committed before the kills"
        for row in episodes:
            record = ep_store.load_episode(session, row_id(row))
            seqs = [e.seq for e in record.events]
            assert seqs == sorted(seqs) and len(set(seqs)) == len(seqs)
            if not record.events:
                continue
            assert record.events[0].kind == "episode_started"
            s = final_snapshot(record_items(stored_events(record.events), record.frames))
            assert s.started and s.user == "short_wheelchair", "a cut-off record still replays"
            scaled += _speed_record_is_gapless(stored_events(record.events))
            replay = EpisodeReplay(session, row_id(row))
            end = replay.at(replay.duration)
            if row.outcome is not None:  # finished, or killed and marked interrupted by a later start
                assert end.outcome == row.outcome, "the replay ends in the stored outcome"
    assert scaled > 0, "the safety monitor's speed scaling was recorded before the kills"


def _speed_record_is_gapless(events) -> int:
    """Replaying up to each recorded speed change gives the robot's own trajectory clock then: no change
    was lost in between (a kill cuts the record's tail only). Returns the changes checked."""
    s, n = Snapshot(), 0
    for e in events:
        if isinstance(e, ev.SpeedScaled) and e.tau is not None and s.motions:
            m = s.motions[ARMS.index(e.arm)]
            assert m.trajectory is not None and abs(m.tau(e.t) - e.tau) < 1e-6, (e, m.tau(e.t))
            n += 1
        s = reduce(s, e)
    return n
