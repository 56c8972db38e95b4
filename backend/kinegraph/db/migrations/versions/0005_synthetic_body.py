"""synthetic body: a skeleton-only motion may carry the synthetic actor's cloud

Revision ID: 0005
Revises: 0004
Create Date: 2026-12-17 23:40:00.000000

Motions stored before this revision keep what they have: no synthetic body wanted, and any cloud
they hold is the sensor's (issue 15).
"""

from alembic import op
import sqlalchemy as sa


revision = '0005'
down_revision = '0004'
branch_labels = None
depends_on = None


def upgrade() -> None:
    with op.batch_alter_table('motions') as batch:
        batch.add_column(sa.Column('synthetic_body', sa.Boolean(), nullable=False, server_default=sa.false()))
        batch.add_column(sa.Column('cloud_synthetic', sa.Boolean(), nullable=False, server_default=sa.false()))
        batch.add_column(sa.Column('body_job_id', sa.String(length=32), nullable=True))


def downgrade() -> None:
    with op.batch_alter_table('motions') as batch:
        batch.drop_column('body_job_id')
        batch.drop_column('cloud_synthetic')
        batch.drop_column('synthetic_body')
