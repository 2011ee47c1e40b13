"""Fixtures of the storage tests: a database at the first schema revision, for the upgrade tests."""

from __future__ import annotations

from dataclasses import dataclass, field

import pytest
from sqlalchemy import Engine, text


@dataclass(frozen=True)
class Revision0001:
    """A database at revision 0001 holding a user with one row in every table that refers to it."""

    rows: dict[str, int] = field(
        default_factory=lambda: {
            "users": 1,
            "constraints": 1,
            "constraint_edits": 1,
            "episodes": 1,
            "events": 1,
            "frame_chunks": 1,
        }  # fmt: skip
    )
    """The rows it holds, per table."""

    def fill(self, engine: Engine) -> None:
        """Migrate an empty database to 0001 and write the rows."""
        from datetime import UTC, datetime

        from alembic import command
        from alembic.config import Config

        from app.storage.db import ALEMBIC_INI, MIGRATIONS_DIR, foreign_keys_off

        cfg = Config(str(ALEMBIC_INI))
        cfg.set_main_option("script_location", str(MIGRATIONS_DIR))
        now = datetime(2026, 1, 2, tzinfo=UTC)
        rows = [
            "INSERT INTO users (id, name, seated, notes, created) VALUES (1, 'ann', :f, '', :now)",
            "INSERT INTO constraints (id, uid, user_id, part, axis, op, bound, ns, nf, source, locked,"
            " version, note, created, updated) VALUES (1, 'c1', 1, 'head', 'x', '>', 0.9, 2, 0, 'learned',"
            " :f, 1, '', :now, :now)",
            "INSERT INTO episodes (id, user_id, task, policy, seed, simulated, started, n_requests, info)"
            " VALUES (1, 1, 'hat', 'paper', 0, :t, :now, 1, '{}')",
            'INSERT INTO constraint_edits (constraint_id, episode_id, who, "when", why)'
            " VALUES (1, 1, 'learner', :now, 'stopped short')",
            "INSERT INTO events (episode_id, seq, t, kind, payload)"
            " VALUES (1, 0, 0.0, 'EpisodeStarted', '{}')",
            "INSERT INTO frame_chunks (episode_id, seq, t0, t1, n_frames, frame, encoding, data)"
            " VALUES (1, 0, 0.0, 1.0, 30, 'world', 'npz', :blob)",
        ]
        with engine.connect() as conn, foreign_keys_off(conn), conn.begin():
            cfg.attributes["connection"] = conn
            command.upgrade(cfg, "0001")
            for sql in rows:
                conn.execute(text(sql), {"f": False, "t": True, "now": now, "blob": b"\x00" * 64})

    def counts(self, engine: Engine) -> dict[str, int]:
        """The rows the database holds now, in the tables of :attr:`rows`."""
        with engine.connect() as c:
            return {t: c.execute(text(f"SELECT count(*) FROM {t}")).scalar_one() for t in self.rows}


@pytest.fixture
def revision_0001() -> Revision0001:
    """``revision_0001.fill(engine)``, ``.counts(engine)``, ``.rows``: an old database to upgrade."""
    return Revision0001()
