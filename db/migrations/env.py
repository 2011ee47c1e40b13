"""Alembic environment: migrates the connection the app hands over, or the URL given.

``app.storage.db.init_db`` passes its own connection in
``config.attributes["connection"]`` (so in-memory SQLite works); from the
command line the database is ``-x url=...`` or the default SQLite file.
A connection handed in must have SQLite's foreign keys off
(``app.storage.db.foreign_keys_off``, as ``init_db`` does): batch mode drops
and re-creates tables, and a DROP with foreign keys on cascades to the rows
that refer to the table.
"""

from logging.config import fileConfig

from alembic import context
from sqlmodel import SQLModel

import app.storage.models  # noqa: F401  (registers the tables on SQLModel.metadata)
from app.storage.db import check_foreign_keys, create_engine_for, foreign_keys_off

config = context.config
target_metadata = SQLModel.metadata


def run(connection) -> None:
    if connection.dialect.name == "sqlite" and connection.exec_driver_sql("PRAGMA foreign_keys").scalar():
        raise RuntimeError(
            "SQLite's foreign keys are on: a batch migration would delete the rows that refer to the "
            "tables it re-creates; migrate inside app.storage.db.foreign_keys_off(connection)"
        )
    context.configure(
        connection=connection,
        target_metadata=target_metadata,
        render_as_batch=connection.dialect.name == "sqlite",  # SQLite cannot ALTER most things
        compare_type=True,
    )
    with context.begin_transaction():
        context.run_migrations()


connection = config.attributes.get("connection")
if connection is not None:
    run(connection)
else:
    if config.config_file_name is not None:
        fileConfig(config.config_file_name)
    url = context.get_x_argument(as_dictionary=True).get("url")
    engine = create_engine_for(url)
    with engine.connect() as conn, foreign_keys_off(conn):
        run(conn)
        check_foreign_keys(conn)
        conn.commit()
