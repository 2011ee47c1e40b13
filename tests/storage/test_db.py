"""Engines, pragmas and the Alembic migration; unreachable databases give StorageError."""

from __future__ import annotations

import pytest
from alembic.autogenerate import compare_metadata
from alembic.migration import MigrationContext
from sqlalchemy import inspect, text
from sqlmodel import Session, SQLModel

import app.storage.models  # noqa: F401
from app.errors import StorageError
from app.storage import check_connection, create_engine_for, create_user, init_db, memory_engine
from app.storage.db import DEFAULT_PATH, default_url, safe_url, session_scope

TABLES = {"users", "constraints", "constraint_edits", "episodes", "events", "frame_chunks", "accounts",
          "user_setting_edits", "audit_events"}  # fmt: skip


def test_default_database_is_the_sqlite_file_under_db():
    assert default_url().startswith("sqlite:///") and default_url().endswith("db/dressing.sqlite")
    assert DEFAULT_PATH.parent.name == "db"


def test_file_database_uses_wal_normal_sync_and_foreign_keys(tmp_path):
    engine = create_engine_for(f"sqlite:///{tmp_path / 'sub' / 'd.sqlite'}")
    init_db(engine)
    with engine.connect() as c:
        assert c.execute(text("PRAGMA journal_mode")).scalar() == "wal"
        assert c.execute(text("PRAGMA synchronous")).scalar() == 1  # NORMAL
        assert c.execute(text("PRAGMA foreign_keys")).scalar() == 1
    assert (tmp_path / "sub" / "d.sqlite").exists()


def test_migration_creates_exactly_the_models_schema(tmp_path):
    engine = create_engine_for(f"sqlite:///{tmp_path / 'm.sqlite'}")
    init_db(engine)
    assert set(inspect(engine).get_table_names()) >= TABLES
    with engine.connect() as c:
        diff = compare_metadata(MigrationContext.configure(c, opts={"compare_type": True}), SQLModel.metadata)
    assert diff == []
    init_db(engine)  # idempotent: already at head
    with engine.connect() as c:
        assert c.execute(text("SELECT version_num FROM alembic_version")).scalar() == _head()


def _head() -> str:
    from alembic.config import Config
    from alembic.script import ScriptDirectory

    from app.storage.db import ALEMBIC_INI, MIGRATIONS_DIR

    cfg = Config(str(ALEMBIC_INI))
    cfg.set_main_option("script_location", str(MIGRATIONS_DIR))
    return ScriptDirectory.from_config(cfg).get_current_head()


def test_in_memory_database_keeps_its_schema_across_sessions():
    engine = memory_engine()
    with Session(engine) as s:
        create_user(s, "ann")
    with Session(engine) as s:
        assert s.execute(text("SELECT name FROM users")).scalar() == "ann"


def test_foreign_keys_are_enforced():
    engine = memory_engine()
    with engine.connect() as c, pytest.raises(Exception, match="FOREIGN KEY"):
        c.execute(
            text(
                "INSERT INTO episodes (user_id, task, policy, seed, simulated, started, n_requests, info)"
                " VALUES (99, 'hat', 'paper', 0, 1, '2025-01-01', 0, '{}')"
            )
        )


def test_unreachable_postgres_is_a_storage_error_without_the_password():
    engine = create_engine_for("postgresql+psycopg2://nurse:s3cret@127.0.0.1:1/clinic")
    with pytest.raises(StorageError) as e:
        init_db(engine)
    msg = str(e.value)
    assert "s3cret" not in msg and "127.0.0.1" in msg and "cannot reach" in msg


def test_bad_urls_and_unwritable_paths_are_storage_errors(tmp_path):
    with pytest.raises(StorageError, match="valid: sqlite"):
        create_engine_for("not a url")
    with pytest.raises(StorageError, match="cannot use database"):
        create_engine_for("nosuchdb://x/y")
    blocker = tmp_path / "file"
    blocker.write_text("")
    with pytest.raises(StorageError, match="cannot create the folder"):
        create_engine_for(f"sqlite:///{blocker / 'inner' / 'd.sqlite'}")


def test_session_scope_turns_database_failures_into_storage_errors():
    engine = memory_engine()
    with pytest.raises(StorageError, match="no such table"), session_scope(engine) as s:
        s.execute(text("SELECT * FROM nowhere"))


def test_safe_url_hides_passwords():
    assert "pw" not in safe_url("postgresql+psycopg2://u:pw@h/db")
    engine = memory_engine()
    check_connection(engine)


def test_upgrading_to_head_keeps_every_users_episodes_constraints_and_their_history(tmp_path, revision_0001):
    engine = create_engine_for(f"sqlite:///{tmp_path / 'old.sqlite'}")
    revision_0001.fill(engine)
    init_db(engine)  # batch migrations re-create users and constraints on SQLite
    assert revision_0001.counts(engine) == revision_0001.rows
    with engine.connect() as c:
        assert c.execute(text("PRAGMA foreign_keys")).scalar() == 1  # on again for the app
        assert c.execute(text("SELECT episode_id FROM constraint_edits")).scalar() == 1


def test_a_migration_with_sqlite_foreign_keys_on_is_refused_before_it_deletes_anything(
    tmp_path, revision_0001
):
    from alembic import command
    from alembic.config import Config

    from app.storage.db import ALEMBIC_INI, MIGRATIONS_DIR

    engine = create_engine_for(f"sqlite:///{tmp_path / 'old.sqlite'}")
    revision_0001.fill(engine)
    cfg = Config(str(ALEMBIC_INI))
    cfg.set_main_option("script_location", str(MIGRATIONS_DIR))
    with pytest.raises(RuntimeError, match="foreign keys are on"), engine.begin() as conn:
        cfg.attributes["connection"] = conn
        command.upgrade(cfg, "head")
    assert revision_0001.counts(engine) == revision_0001.rows


def test_every_migration_downgrades_and_the_chain_upgrades_again(tmp_path, downgrade_db):
    engine = create_engine_for(f"sqlite:///{tmp_path / 'm.sqlite'}")
    init_db(engine)
    downgrade_db(engine)
    assert set(inspect(engine).get_table_names()) <= {"alembic_version"}
    init_db(engine)
    with engine.connect() as c:
        diff = compare_metadata(MigrationContext.configure(c, opts={"compare_type": True}), SQLModel.metadata)
    assert diff == []
