"""Episodes: where the person's frames came from (simulated, live tracker, recording).

Revision ID: 0004
Revises: 0001
Create Date: 2026-12-16

Every episode stored before this revision came from the simulated person
(batch runs and the live app's simulated user): they become "simulated".
"""

from collections.abc import Sequence

import sqlalchemy as sa
import sqlmodel
from alembic import op


revision: str = '0004'
down_revision: str | None = '0001'
branch_labels: str | Sequence[str] | None = None
depends_on: str | Sequence[str] | None = None


def upgrade() -> None:
    with op.batch_alter_table('episodes', schema=None) as batch_op:
        batch_op.add_column(
            sa.Column('source', sqlmodel.sql.sqltypes.AutoString(), nullable=False, server_default='simulated')
        )
        batch_op.create_check_constraint('ck_episodes_source', "source IN ('simulated', 'live', 'recording')")
        batch_op.create_index('ix_episodes_started', ['started'], unique=False)


def downgrade() -> None:
    with op.batch_alter_table('episodes', schema=None) as batch_op:
        batch_op.drop_index('ix_episodes_started')
        batch_op.drop_constraint('ck_episodes_source', type_='check')
        batch_op.drop_column('source')
