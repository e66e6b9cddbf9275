"""Skills get ``generation``, the count of changes of their model and via-points (processes
sharing a database compare it with their caches); the pre-Alembic ``schema_info`` table goes
(``alembic_version`` holds the revision now).

A column already there (a table rebuilt by revision 0002) is left as it is.

Revision ID: 0004
Revises: 0003
"""

import sqlalchemy as sa
from alembic import op

from app.store.migrations import LEGACY_TABLE
from app.store.migrations.columns import columns

revision = "0004"
down_revision = "0003"


def upgrade() -> None:
    """Adds ``skills.generation`` (0) and drops ``schema_info``."""
    connection = op.get_bind()
    if "generation" not in columns(connection, "skills"):
        op.add_column("skills", sa.Column("generation", sa.Integer(), nullable=False, server_default="0"))
    if LEGACY_TABLE in sa.inspect(connection).get_table_names():
        op.drop_table(LEGACY_TABLE)
