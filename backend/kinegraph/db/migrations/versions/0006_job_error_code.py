"""job error codes: a failed job's error as a message code and parameters

Revision ID: 0006
Revises: 0005
Create Date: 2026-12-17 23:50:00.000000

Beside the English ``error`` (kept for scripts), the code and parameters the editor renders in
the author's language (``kinegraph.messages``; issue 15). Jobs that ended before have none.
"""

from alembic import op
import sqlalchemy as sa


revision = '0006'
down_revision = '0005'
branch_labels = None
depends_on = None


def upgrade() -> None:
    with op.batch_alter_table('jobs') as batch:
        batch.add_column(sa.Column('error_code', sa.String(length=64), nullable=True))
        batch.add_column(sa.Column('error_params', sa.JSON(), nullable=True))


def downgrade() -> None:
    with op.batch_alter_table('jobs') as batch:
        batch.drop_column('error_params')
        batch.drop_column('error_code')
