"""Therapist workspace: users can be deactivated, a therapist's starting confidence per
constraint, login failures and lock-outs on accounts, and the audit of logins and record changes.

Revision ID: 0003
Revises: 0001
Create Date: 2026-12-16
"""

from collections.abc import Sequence

import sqlalchemy as sa
import sqlmodel
from alembic import op

from app.storage.migration_ops import add_columns, create_table, drop_columns

revision: str = "0003"
down_revision: str | None = "0006"  # chained after main's 0006 on merging main
branch_labels: str | Sequence[str] | None = None
depends_on: str | Sequence[str] | None = None


def upgrade() -> None:
    add_columns("users", sa.Column("active", sa.Boolean(), nullable=False, server_default=sa.true()))
    with op.batch_alter_table("constraints", schema=None) as b:
        b.add_column(sa.Column("conf0", sa.Float(), nullable=True))
        b.create_check_constraint("ck_constraints_conf0", "conf0 IS NULL OR (conf0 >= 0 AND conf0 <= 1)")
    add_columns(
        "accounts",
        sa.Column("failed_logins", sa.Integer(), nullable=False, server_default="0"),
        sa.Column("locked_until", sa.DateTime(timezone=True), nullable=True),
        sa.Column("last_login", sa.DateTime(timezone=True), nullable=True),
    )
    create_table(
        "audit_events",
        sa.Column("id", sa.Integer(), nullable=False),
        sa.Column("when", sa.DateTime(timezone=True), nullable=False),
        sa.Column("who", sqlmodel.sql.sqltypes.AutoString(), nullable=False),
        sa.Column("client", sqlmodel.sql.sqltypes.AutoString(), nullable=False),
        sa.Column("action", sqlmodel.sql.sqltypes.AutoString(), nullable=False),
        sa.Column("target", sqlmodel.sql.sqltypes.AutoString(), nullable=False),
        sa.Column("detail", sqlmodel.sql.sqltypes.AutoString(), nullable=False),
        sa.Column("before", sa.JSON(), nullable=True),
        sa.Column("after", sa.JSON(), nullable=True),
        sa.PrimaryKeyConstraint("id"),
        index=("action", "target"),
    )


def downgrade() -> None:
    op.drop_table("audit_events")
    drop_columns("accounts", "last_login", "locked_until", "failed_logins")
    with op.batch_alter_table("constraints", schema=None) as b:
        b.drop_constraint("ck_constraints_conf0", type_="check")
        b.drop_column("conf0")
    drop_columns("users", "active")
