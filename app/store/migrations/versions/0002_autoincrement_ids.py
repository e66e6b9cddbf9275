"""Schema version 2: every table rebuilt with AUTOINCREMENT ids, rows and ids kept.

Only SQLite files can be at version 1 (PostgreSQL databases start at a later revision). SQLite
cannot add AUTOINCREMENT to an existing table: each one is renamed, created anew from the
current models and refilled with the columns it had (later columns get their defaults, and the
later revisions leave them as they are). The old indexes are dropped first (their names are
reused).

Revision ID: 0002
Revises: 0001
"""

from alembic import op
from sqlalchemy import text

from app.store.migrations.columns import columns
from app.store.models import Base

revision = "0002"
down_revision = "0001"


def upgrade() -> None:
    """Rebuilds every table of the models."""
    connection = op.get_bind()
    tables = Base.metadata.sorted_tables
    indexes = connection.execute(
        text("SELECT name FROM sqlite_master WHERE type = 'index' AND sql IS NOT NULL")
    ).scalars()
    for name in list(indexes):
        connection.exec_driver_sql(f'DROP INDEX "{name}"')
    for table in tables:
        connection.exec_driver_sql(f'ALTER TABLE "{table.name}" RENAME TO "{table.name}_v1"')
    Base.metadata.create_all(connection, tables=tables)
    for table in tables:
        old = columns(connection, f"{table.name}_v1")
        names = ", ".join(f'"{column.name}"' for column in table.columns if column.name in old)
        connection.exec_driver_sql(
            f'INSERT INTO "{table.name}" ({names}) SELECT {names} FROM "{table.name}_v1"'
        )
    for table in reversed(tables):
        connection.exec_driver_sql(f'DROP TABLE "{table.name}_v1"')
