"""The studio's SQLite database: opening, schema check and sessions.

One :class:`Store` per database file. Writers go through :meth:`Store.transaction`, which
serializes them with a lock (SQLite allows one writer at a time) and starts each with
``BEGIN IMMEDIATE``, so a write never fails half-way because another connection wrote first.
Readers use :meth:`Store.read`; in WAL mode they neither block nor wait for the writer and see
the database as of their first query.
"""

from __future__ import annotations

import sqlite3
import threading
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from types import TracebackType
from typing import Any

import platformdirs
from sqlalchemy import Connection, create_engine, event, inspect, select
from sqlalchemy.exc import SQLAlchemyError
from sqlalchemy.orm import Session, sessionmaker

from app.store.models import SCHEMA_VERSION, Base, SchemaInfo
from vmp.exceptions import VmpError

_IMMEDIATE = "vmp_begin_immediate"  # execution option: begin with a write lock


class StoreError(VmpError):
    """The database or a stored value cannot be used (wrong schema version, corrupt bytes)."""


def default_path() -> Path:
    """Returns the database file used when none is given: ``studio.sqlite3`` in the user data dir."""
    return platformdirs.user_data_path("vmp-studio") / "studio.sqlite3"


def _on_connect(dbapi_connection: sqlite3.Connection, _record: Any) -> None:
    """Configures a new SQLite connection and hands transaction control to SQLAlchemy."""
    dbapi_connection.isolation_level = None  # sqlite3 emits no BEGIN of its own; _on_begin does
    cursor = dbapi_connection.cursor()
    cursor.execute("PRAGMA foreign_keys=ON")
    cursor.execute("PRAGMA journal_mode=WAL")
    cursor.execute("PRAGMA synchronous=NORMAL")
    cursor.close()


def _on_begin(connection: Connection) -> None:
    """Begins a real transaction: DDL and reads included, immediate for writers."""
    immediate = connection.get_execution_options().get(_IMMEDIATE, False)
    connection.exec_driver_sql("BEGIN IMMEDIATE" if immediate else "BEGIN")


class Store:
    """The studio database in one SQLite file.

    A new or empty file gets the tables and ``schema_info.version`` = :data:`SCHEMA_VERSION`
    in one transaction; a file of another version is refused. Usable as a context manager
    that closes the store.

    Attributes:
        path: The database file.
    """

    def __init__(self, path: str | Path) -> None:
        """Opens (creating if needed) the database at ``path``.

        Args:
            path: The SQLite file; missing parent directories are created.

        Raises:
            StoreError: If the file is not an SQLite database, or one of another schema version
                or of another program.
        """
        self.path = Path(path)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self._engine = create_engine(f"sqlite:///{self.path}", connect_args={"check_same_thread": False})
        event.listen(self._engine, "connect", _on_connect)
        event.listen(self._engine, "begin", _on_begin)
        self._writer = self._engine.execution_options(**{_IMMEDIATE: True})
        self._read_sessions = sessionmaker(self._engine, expire_on_commit=False)
        self._write_sessions = sessionmaker(self._writer, expire_on_commit=False)
        self._write_lock = threading.Lock()
        try:
            self._prepare_schema()
        except SQLAlchemyError as exc:
            self._engine.dispose()
            raise StoreError(f"cannot open the database {self.path}: {exc}") from exc
        except BaseException:
            self._engine.dispose()
            raise

    def _prepare_schema(self) -> None:
        """Creates the tables in an empty database, or checks the schema version of a used one."""
        with self._write_lock, self._writer.begin() as connection:
            tables = inspect(connection).get_table_names()
            if not tables:
                Base.metadata.create_all(connection)
                with Session(connection) as session:
                    session.add(SchemaInfo(key="version", value=str(SCHEMA_VERSION)))
                    session.flush()
                return
            found = None
            if SchemaInfo.__tablename__ in tables:
                query = select(SchemaInfo.value).where(SchemaInfo.key == "version")
                found = connection.execute(query).scalar_one_or_none()
            if found != str(SCHEMA_VERSION):
                what = f"schema version {found}" if found is not None else "no VMP Studio schema version"
                raise StoreError(
                    f"the database {self.path} has {what}, this program needs {SCHEMA_VERSION}; "
                    "use another --db file or remove this one"
                )

    @contextmanager
    def transaction(self) -> Iterator[Session]:
        """Opens a session for writing, one writer at a time.

        The session commits when the block ends and rolls back (re-raising) on any exception.
        Objects stay loaded after the commit (``expire_on_commit=False``); attributes not loaded
        by then cannot be lazy-loaded once the session is closed. Not reentrant: do not open a
        transaction inside another one in the same thread.

        Yields:
            The session.
        """
        with self._write_lock, self._write_sessions.begin() as session:
            yield session

    @contextmanager
    def read(self) -> Iterator[Session]:
        """Opens a session for reading, concurrent with the writer and other readers.

        Nothing is committed: any change made in the session is rolled back when the block ends.

        Yields:
            The session.
        """
        with self._read_sessions() as session:
            try:
                yield session
            finally:
                session.rollback()

    def close(self) -> None:
        """Closes all connections; sessions opened afterwards reconnect."""
        self._engine.dispose()

    def __enter__(self) -> Store:
        """Returns the store itself."""
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        traceback: TracebackType | None,
    ) -> None:
        """Closes the store."""
        self.close()
