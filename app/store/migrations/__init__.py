"""Schema revisions of the studio database, as Alembic migrations (``versions/``).

A new database gets the tables of the models and is stamped with the newest revision; an older
one is upgraded step by step inside the opening transaction, so an upgrade either completes or
leaves the database as it was. Databases written before Alembic kept their version in a
``schema_info`` table: versions 1 to 3 are stamped as revisions ``0001`` to ``0003`` first, and
revision ``0004`` drops that table.

A new revision: a file in ``versions/`` whose ``down_revision`` is the newest one, with an
``upgrade()`` that works on SQLite and PostgreSQL.
"""

from __future__ import annotations

import threading
from functools import cache
from pathlib import Path

from alembic import command
from alembic.config import Config
from alembic.runtime.migration import MigrationContext
from alembic.script import ScriptDirectory
from alembic.util import CommandError
from sqlalchemy import Connection, inspect, text

from app.store.models import Base

#: The table of the schema versions before Alembic (key "version", value "1" to "3").
LEGACY_TABLE = "schema_info"
_LEGACY_REVISIONS = {"1": "0001", "2": "0002", "3": "0003"}
#: Alembic's ``context`` and ``op`` are process-wide proxies: one preparation at a time per process
#: (other processes wait on the database's own lock, see :meth:`app.store.backend.Backend.lock_schema`).
_PREPARING = threading.Lock()


class SchemaVersionError(Exception):
    """The database holds another program's tables, or a schema revision this one cannot upgrade."""


def _config(connection: Connection | None = None) -> Config:
    """Alembic's configuration of these revisions, running ``env.py`` on ``connection``."""
    config = Config()
    config.set_main_option("script_location", str(Path(__file__).parent))
    config.attributes["connection"] = connection
    return config


@cache
def head() -> str:
    """The newest schema revision (what this program needs)."""
    revision = ScriptDirectory.from_config(_config()).get_current_head()
    assert revision is not None
    return revision


def prepare_schema(connection: Connection) -> str | None:
    """Brings the database to :func:`head`: creates an empty one, upgrades an older one.

    Args:
        connection: A connection inside the opening transaction.

    Returns:
        What the database had before an upgrade ("revision 0003", "schema version 2"), or None if
        it was empty or already at :func:`head`.

    Raises:
        SchemaVersionError: If the database has tables but no VMP Studio schema version, or a
            version or revision this program does not know (a newer program's).
    """
    with _PREPARING:
        return _prepare(connection)


def _prepare(connection: Connection) -> str | None:
    """:func:`prepare_schema` without the lock."""
    tables = inspect(connection).get_table_names()
    config = _config(connection)
    if not tables:
        Base.metadata.create_all(connection)
        command.stamp(config, head())
        return None
    current = MigrationContext.configure(connection).get_current_revision()
    if current is None:
        found = _legacy_revision(connection, tables)
        command.stamp(config, _LEGACY_REVISIONS[found])
        old = f"schema version {found}"
    else:
        try:
            ScriptDirectory.from_config(config).get_revision(current)
        except CommandError as exc:
            raise SchemaVersionError(
                f"schema revision {current}, which this program does not know (a newer VMP Studio "
                f"wrote it?); this program needs revision {head()} or an older one to upgrade"
            ) from exc
        old = f"revision {current}"
    if current == head():
        return None
    command.upgrade(config, "head")
    return old


def _legacy_revision(connection: Connection, tables: list[str]) -> str:
    """The pre-Alembic version of a database without ``alembic_version`` ("1" to "3")."""
    found = None
    if LEGACY_TABLE in tables:
        query = text(f"SELECT value FROM {LEGACY_TABLE} WHERE key = 'version'")
        found = connection.execute(query).scalar_one_or_none()
    if found is None:
        raise SchemaVersionError(
            f"no VMP Studio schema version (tables {', '.join(sorted(tables)[:5])}: another "
            f"program's?); this program needs revision {head()}"
        )
    if found not in _LEGACY_REVISIONS:
        raise SchemaVersionError(
            f"schema version {found}, which this program cannot upgrade (it upgrades versions "
            f"{', '.join(_LEGACY_REVISIONS)}); this program needs revision {head()}"
        )
    return found
