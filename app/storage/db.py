"""Database engines and the schema migration (DESIGN section 4).

SQLite under ``db/`` by default, in WAL mode with ``synchronous=NORMAL`` and
foreign keys on (set on every new connection), so that a killed process never
corrupts the file and loses at most an uncommitted transaction. ``sqlite://``
gives an in-memory database on one shared connection (tests, batch runs). The
same code takes a PostgreSQL URL (``postgresql+psycopg2://user:pw@host/db``),
for several robots sharing one clinic's records.

The schema is Alembic's (``db/migrations``); :func:`init_db` upgrades to head
on the engine's own connection, which also works for in-memory SQLite.
"""

from __future__ import annotations

from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

from sqlalchemy import Connection, Engine, create_engine, event, text
from sqlalchemy.engine import URL, make_url
from sqlalchemy.exc import ArgumentError, SQLAlchemyError
from sqlalchemy.pool import StaticPool
from sqlmodel import Session

from app.errors import StorageError
from app.paths import PROJECT_ROOT

PROJECT_DIR = PROJECT_ROOT
DB_DIR = PROJECT_DIR / "db"
DEFAULT_PATH = DB_DIR / "dressing.sqlite"
ALEMBIC_INI = DB_DIR / "alembic.ini"
MIGRATIONS_DIR = DB_DIR / "migrations"
SQLITE_BUSY_TIMEOUT_S = 30.0  # writers wait this long for each other's locks
CONNECT_TIMEOUT_S = 5  # [s] a PostgreSQL server that does not answer in time is unreachable
VALID_URLS = (
    "sqlite:///path/file.sqlite, sqlite:// for memory, postgresql+psycopg2://user:password@host/dbname"
)


def default_url() -> str:
    return f"sqlite:///{DEFAULT_PATH}"


def safe_url(url: URL | str) -> str:
    """The URL as text with any password hidden, for messages."""
    try:
        return make_url(url).render_as_string(hide_password=True)
    except ArgumentError:
        return "<unreadable URL>"


def create_engine_for(url: str | None = None, *, echo: bool = False) -> Engine:
    """An engine for ``url`` (default: the SQLite file ``db/dressing.sqlite``).

    Raises StorageError for a URL that cannot be used (the message hides the
    password). Connecting happens lazily; :func:`check_connection` or
    :func:`init_db` find an unreachable server.
    """
    raw = default_url() if url is None else url
    try:
        u = make_url(raw)
    except ArgumentError:
        raise StorageError(f"invalid database URL (valid: {VALID_URLS})") from None
    if u.drivername == "postgresql":  # SQLAlchemy 2.1 would take psycopg 3; the driver here is psycopg2
        u = u.set(drivername="postgresql+psycopg2")
    try:
        if u.get_backend_name() == "sqlite":
            return _sqlite_engine(u, echo)
        connect_args = {"connect_timeout": CONNECT_TIMEOUT_S} if u.get_backend_name() == "postgresql" else {}
        return create_engine(u, echo=echo, pool_pre_ping=True, connect_args=connect_args)
    except ImportError as e:  # a dialect whose driver is not installed (mysql://, postgresql+asyncpg://)
        raise StorageError(
            f"cannot use database {safe_url(u)}: its driver is not installed ({e}); valid: {VALID_URLS}"
        ) from None
    except SQLAlchemyError as e:
        raise StorageError(f"cannot use database {safe_url(u)}: {e} (valid: {VALID_URLS})") from None
    except OSError as e:
        raise StorageError(f"cannot use database {safe_url(u)}: {e}") from None


def _sqlite_engine(u: URL, echo: bool) -> Engine:
    memory = u.database in (None, "", ":memory:")
    if memory:
        engine = create_engine(
            "sqlite://", echo=echo, poolclass=StaticPool, connect_args={"check_same_thread": False}
        )
    else:
        path = Path(u.database or "")  # "sqlite://" (no path) is the in-memory branch above
        try:
            path.parent.mkdir(parents=True, exist_ok=True)
        except OSError as e:
            raise StorageError(f"cannot create the folder of database {safe_url(u)}: {e.strerror}") from None
        engine = create_engine(
            u, echo=echo, connect_args={"check_same_thread": False, "timeout": SQLITE_BUSY_TIMEOUT_S}
        )

    @event.listens_for(engine, "connect")
    def _pragmas(dbapi_conn: Any, _record: Any) -> None:
        cur = dbapi_conn.cursor()
        if not memory:
            cur.execute("PRAGMA journal_mode=WAL")
        cur.execute("PRAGMA synchronous=NORMAL")
        cur.execute("PRAGMA foreign_keys=ON")
        cur.execute(f"PRAGMA busy_timeout={int(SQLITE_BUSY_TIMEOUT_S * 1000)}")
        cur.close()

    return engine


def check_connection(engine: Engine) -> None:
    """Connect once; StorageError naming the database (password hidden) and what failed."""
    try:
        with engine.connect() as conn:
            conn.execute(text("SELECT 1"))
    except SQLAlchemyError as e:
        raise StorageError(f"cannot reach database {safe_url(engine.url)}: {error_reason(e)}") from None


def init_db(engine: Engine) -> None:
    """Create or upgrade the schema to the newest migration (``alembic upgrade head``)."""
    from alembic import command
    from alembic.config import Config
    from alembic.util.exc import CommandError

    check_connection(engine)
    cfg = Config(str(ALEMBIC_INI))
    cfg.set_main_option("script_location", str(MIGRATIONS_DIR))
    try:
        with engine.connect() as conn, foreign_keys_off(conn), conn.begin():
            cfg.attributes["connection"] = conn
            command.upgrade(cfg, "head")
            check_foreign_keys(conn)
    except (SQLAlchemyError, CommandError) as e:
        raise StorageError(f"cannot migrate database {safe_url(engine.url)}: {error_reason(e)}") from None


@contextmanager
def foreign_keys_off(conn: Connection) -> Iterator[None]:
    """SQLite: foreign keys off on ``conn`` while it migrates, on again afterwards.

    Alembic's batch mode changes a SQLite table by copying it, dropping it and renaming the copy;
    with foreign keys on, the DROP deletes every row that refers to the table through its
    ON DELETE CASCADE (adding a column to ``users`` deleted every episode and constraint of every
    user). SQLite ignores the pragma inside a transaction, so it is set before one begins and
    read back. No-op on other databases (they alter tables in place).
    """
    if conn.dialect.name != "sqlite":
        yield
        return
    _set_foreign_keys(conn, False)
    try:
        yield
    finally:
        _set_foreign_keys(conn, True)


def _set_foreign_keys(conn: Connection, on: bool) -> None:
    if conn.in_transaction():
        conn.commit()
    conn.exec_driver_sql(f"PRAGMA foreign_keys={'ON' if on else 'OFF'}")
    now = conn.exec_driver_sql("PRAGMA foreign_keys").scalar()
    conn.commit()
    if bool(now) != on:
        state = "on" if on else "off"
        raise StorageError(f"SQLite did not turn foreign keys {state} (inside a transaction?)")


def check_foreign_keys(conn: Connection) -> None:
    """SQLite: every reference still resolves (``PRAGMA foreign_key_check``), else StorageError."""
    if conn.dialect.name != "sqlite":
        return
    bad = conn.exec_driver_sql("PRAGMA foreign_key_check").fetchall()
    if bad:
        tables = sorted({row[0] for row in bad})
        raise StorageError(f"the migration left {len(bad)} rows whose references do not resolve in {tables}")


def memory_engine() -> Engine:
    """A fresh in-memory database with the schema: for tests and batch runs."""
    engine = create_engine_for("sqlite://")
    init_db(engine)
    return engine


@contextmanager
def session_scope(engine: Engine) -> Iterator[Session]:
    """A session whose database errors become StorageError naming the database."""
    session = Session(engine, expire_on_commit=False)
    try:
        yield session
    except SQLAlchemyError as e:
        session.rollback()
        raise StorageError(f"database {safe_url(engine.url)}: {error_reason(e)}") from None
    finally:
        session.close()


def error_reason(e: Exception) -> str:
    """The first line of what the database driver said."""
    orig = getattr(e, "orig", None)
    return str(orig if orig is not None else e).strip().splitlines()[0]
