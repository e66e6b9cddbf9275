"""Schema version 3: demonstrations get ``excluded`` (all included), revisions ``params`` and
``previous_params`` (None: every older revision was a via-point change).

A column already there (a table rebuilt by revision 0002) is left as it is.

Revision ID: 0003
Revises: 0002
"""

import sqlalchemy as sa
from alembic import op

from app.store.migrations.columns import columns

revision = "0003"
down_revision = "0002"

_ADDED = {
    "demonstrations": [sa.Column("excluded", sa.Boolean(), nullable=False, server_default=sa.false())],
    "via_point_revisions": [sa.Column("params", sa.JSON()), sa.Column("previous_params", sa.JSON())],
}


def upgrade() -> None:
    """Adds the columns missing."""
    for table, added in _ADDED.items():
        present = columns(op.get_bind(), table)
        for column in added:
            if column.name not in present:
                op.add_column(table, column)
