"""A per-user stillness tolerance and the audit of user settings (issue 16).

Revision ID: 0006
Revises: 0004
Create Date: 2026-12-16
"""

from collections.abc import Sequence

import sqlalchemy as sa
import sqlmodel
from alembic import op

from app.storage.migration_ops import add_columns, create_table, drop_columns

revision: str = "0006"
down_revision: str | None = "0004"  # chained after main's 0004 on merging main
branch_labels: str | Sequence[str] | None = None
depends_on: str | Sequence[str] | None = None


def upgrade() -> None:
    add_columns("users", sa.Column("stillness_tolerance_m", sa.Float(), nullable=True))
    create_table(
        "user_setting_edits",
        sa.Column("id", sa.Integer(), nullable=False),
        sa.Column("user_id", sa.Integer(), nullable=False),
        sa.Column("setting", sqlmodel.sql.sqltypes.AutoString(), nullable=False),
        sa.Column("who", sqlmodel.sql.sqltypes.AutoString(), nullable=False),
        sa.Column("when", sa.DateTime(timezone=True), nullable=False),
        sa.Column("before", sa.Float(), nullable=True),
        sa.Column("after", sa.Float(), nullable=True),
        sa.Column("why", sqlmodel.sql.sqltypes.AutoString(), nullable=False),
        sa.ForeignKeyConstraint(["user_id"], ["users.id"], ondelete="CASCADE"),
        sa.PrimaryKeyConstraint("id"),
        index=("user_id",),
    )


def downgrade() -> None:
    op.drop_table("user_setting_edits")
    drop_columns("users", "stillness_tolerance_m")
