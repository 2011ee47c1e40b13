"""What the Alembic migrations (``db/migrations/versions``) repeat, written once.

A table comes with its single-column indexes, named ``ix_<table>_<column>`` as
Alembic's autogenerate names them (and as ``app.storage.models`` declares them
with ``index=True``); dropping a table drops its indexes with it, on SQLite and
PostgreSQL alike, so a downgrade needs only :func:`op.drop_table`.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import sqlalchemy as sa
from alembic import op


def create_table(
    name: str, *elements: sa.schema.SchemaItem, index: Sequence[str] = (), unique: Sequence[str] = ()
) -> None:
    """``op.create_table(name, *elements)``, then an index per column of ``index`` and a unique
    index per column of ``unique`` (in a batch, so that SQLite takes them too)."""
    op.create_table(name, *elements)
    if not (index or unique):
        return
    with op.batch_alter_table(name, schema=None) as b:
        for column in (*unique, *index):
            b.create_index(b.f(f"ix_{name}_{column}"), [column], unique=column in unique)


def add_columns(table: str, *columns: sa.Column[Any]) -> None:
    """Add ``columns`` to ``table`` (in a batch: SQLite rebuilds the table when it must)."""
    with op.batch_alter_table(table, schema=None) as b:
        for c in columns:
            b.add_column(c)


def drop_columns(table: str, *names: str) -> None:
    """Drop the columns ``names`` of ``table`` (the downgrade of :func:`add_columns`)."""
    with op.batch_alter_table(table, schema=None) as b:
        for n in names:
            b.drop_column(n)
