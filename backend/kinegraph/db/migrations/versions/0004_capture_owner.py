"""capture owner: the account token that opened a capture

Revision ID: 0004
Revises: 0003
Create Date: 2026-12-17 21:00:00.000000

Captures opened before this revision have no owner (NULL) and stay open to any token with the
capture scope, as they were; every capture opened since is its opening token's (issue 13).
"""

from alembic import op
import sqlalchemy as sa


revision = '0004'
down_revision = '0003'
branch_labels = None
depends_on = None


def upgrade() -> None:
    with op.batch_alter_table('captures') as batch:
        batch.add_column(sa.Column('owner_token_id', sa.String(length=32), nullable=True))


def downgrade() -> None:
    with op.batch_alter_table('captures') as batch:
        batch.drop_column('owner_token_id')
