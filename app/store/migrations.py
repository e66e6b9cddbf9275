"""Creating the tables of a new database and upgrading those of an older schema version.

Each step takes a database of version ``n`` to ``n + 1`` inside the opening transaction, so an
upgrade either completes or leaves the file as it was.
"""

from __future__ import annotations

from collections.abc import Callable

from sqlalchemy import Connection, select, text, update
from sqlalchemy.orm import Session

from app.store.models import SCHEMA_VERSION, Base, SchemaInfo


class SchemaVersionError(Exception):
    """The database holds another program's tables, or a schema version this one cannot upgrade."""


def create_schema(connection: Connection) -> None:
    """Creates every table of :data:`SCHEMA_VERSION` in an empty database."""
    Base.metadata.create_all(connection)
    with Session(connection) as session:
        session.add(SchemaInfo(key="version", value=str(SCHEMA_VERSION)))
        session.flush()


def upgrade_schema(connection: Connection, tables: list[str]) -> int | None:
    """Brings a used database to :data:`SCHEMA_VERSION`.

    Args:
        connection: A connection inside the opening transaction, with foreign keys off.
        tables: The names of the tables the database holds.

    Returns:
        The version the database had before (None if it already had the current one).

    Raises:
        SchemaVersionError: If the database has no VMP Studio schema version or a newer or
            unknown one.
    """
    found = None
    if SchemaInfo.__tablename__ in tables:
        query = select(SchemaInfo.value).where(SchemaInfo.key == "version")
        found = connection.execute(query).scalar_one_or_none()
    if found == str(SCHEMA_VERSION):
        return None
    if found is None or not found.isdigit() or int(found) not in _STEPS:
        what = f"schema version {found}" if found is not None else "no VMP Studio schema version"
        raise SchemaVersionError(f"{what}, this program needs {SCHEMA_VERSION}")
    for version in range(int(found), SCHEMA_VERSION):
        _STEPS[version](connection)
    connection.execute(
        update(SchemaInfo).where(SchemaInfo.key == "version").values(value=str(SCHEMA_VERSION))
    )
    return int(found)


def _columns(connection: Connection, table: str) -> set[str]:
    """The names of the columns ``table`` has in the database."""
    return {row[1] for row in connection.exec_driver_sql(f'PRAGMA table_info("{table}")')}


def _rebuild_with_autoincrement(connection: Connection) -> None:
    """Version 1 -> 2: every table is rebuilt with AUTOINCREMENT ids, rows and ids kept.

    SQLite cannot add AUTOINCREMENT to an existing table: each one is renamed, created anew from
    the current models and refilled with the columns it had (later columns get their defaults).
    The old indexes are dropped first (their names are reused).
    """
    tables = [table for table in Base.metadata.sorted_tables if table.name != SchemaInfo.__tablename__]
    indexes = connection.execute(
        text("SELECT name FROM sqlite_master WHERE type = 'index' AND sql IS NOT NULL")
    ).scalars()
    for name in list(indexes):
        connection.exec_driver_sql(f'DROP INDEX "{name}"')
    for table in tables:
        connection.exec_driver_sql(f'ALTER TABLE "{table.name}" RENAME TO "{table.name}_v1"')
    Base.metadata.create_all(connection, tables=tables)
    for table in tables:
        old = _columns(connection, f"{table.name}_v1")
        columns = ", ".join(f'"{column.name}"' for column in table.columns if column.name in old)
        connection.exec_driver_sql(
            f'INSERT INTO "{table.name}" ({columns}) SELECT {columns} FROM "{table.name}_v1"'
        )
    for table in reversed(tables):
        connection.exec_driver_sql(f'DROP TABLE "{table.name}_v1"')


def _add_exclusion_and_fit_revisions(connection: Connection) -> None:
    """Version 2 -> 3: demonstrations get ``excluded`` (all included), revisions ``params`` and
    ``previous_params`` (None: every older revision was a via-point change).

    A column already there (a table rebuilt by the step from version 1) is left as it is.
    """
    added = {
        "demonstrations": {"excluded": "BOOLEAN NOT NULL DEFAULT 0"},
        "via_point_revisions": {"params": "JSON", "previous_params": "JSON"},
    }
    for table, columns in added.items():
        present = _columns(connection, table)
        for name, ddl in columns.items():
            if name not in present:
                connection.exec_driver_sql(f'ALTER TABLE "{table}" ADD COLUMN "{name}" {ddl}')


#: The upgrade step from each older version to the next.
_STEPS: dict[int, Callable[[Connection], None]] = {
    1: _rebuild_with_autoincrement,
    2: _add_exclusion_and_fit_revisions,
}
