"""The studio's SQLite database: opening, schema check and sessions.

One :class:`Store` per database file at a time: opening takes an exclusive OS lock on
``<file>.lock`` for the store's life (released by :meth:`Store.close`, and by the OS when the
process dies), so a second server on the same file is refused instead of serving stale caches.
Opening also checks the file (``PRAGMA quick_check``), upgrades an older schema
(:mod:`app.store.migrations`) and marks work that a stopped server left running as failed
(:mod:`app.store.recovery`).

Writers go through :meth:`Store.transaction`, which serializes them with a lock (SQLite allows
one writer at a time) and starts each with ``BEGIN IMMEDIATE``, so a write never fails half-way
because another connection wrote first. Readers use :meth:`Store.read`; in WAL mode they neither
block nor wait for the writer and see the database as of their first query.
"""

from __future__ import annotations

import logging
import sqlite3
import threading
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from types import TracebackType

import filelock
import platformdirs
from sqlalchemy import Connection, create_engine, event, inspect, text
from sqlalchemy.exc import SQLAlchemyError
from sqlalchemy.orm import Session, sessionmaker

from app.store.migrations import SchemaVersionError, create_schema, upgrade_schema
from app.store.models import SCHEMA_VERSION
from app.store.recovery import fail_interrupted
from vmp.exceptions import VmpError

logger = logging.getLogger(__name__)

_IMMEDIATE = "vmp_begin_immediate"  # execution option: begin with a write lock


class StoreError(VmpError):
    """The database or a stored value cannot be used (wrong schema version, corrupt bytes)."""


def default_path() -> Path:
    """Returns the database file used when none is given: ``studio.sqlite3`` in the user data dir."""
    return platformdirs.user_data_path("vmp-studio") / "studio.sqlite3"


def _configure(dbapi_connection: sqlite3.Connection, max_bytes: int | None) -> None:
    """Configures a new SQLite connection and hands transaction control to SQLAlchemy."""
    dbapi_connection.isolation_level = None  # sqlite3 emits no BEGIN of its own; _on_begin does
    cursor = dbapi_connection.cursor()
    cursor.execute("PRAGMA foreign_keys=ON")
    cursor.execute("PRAGMA journal_mode=WAL")
    cursor.execute("PRAGMA synchronous=NORMAL")
    if max_bytes is not None:
        page_size = cursor.execute("PRAGMA page_size").fetchone()[0]
        cursor.execute(f"PRAGMA max_page_count={max(1, max_bytes // page_size)}")
    cursor.close()


def _on_begin(connection: Connection) -> None:
    """Begins a real transaction: DDL and reads included, immediate for writers."""
    immediate = connection.get_execution_options().get(_IMMEDIATE, False)
    connection.exec_driver_sql("BEGIN IMMEDIATE" if immediate else "BEGIN")


def lock_path(path: Path) -> Path:
    """The sidecar file a store locks while it has ``path`` open: ``<path>.lock``."""
    return path.with_name(path.name + ".lock")


class Store:
    """The studio database in one SQLite file.

    A new or empty file gets the tables and ``schema_info.version`` = :data:`SCHEMA_VERSION`
    in one transaction; an older version is upgraded, another one refused. Usable as a context
    manager that closes the store.

    Attributes:
        path: The database file.
    """

    def __init__(self, path: str | Path, max_bytes: int | None = None) -> None:
        """Opens (creating if needed) the database at ``path``.

        Args:
            path: The SQLite file; missing parent directories are created.
            max_bytes: Largest size of the file in bytes (None: as large as the disk allows).
                A write beyond it fails as on a full disk ("database or disk is full") and
                changes nothing.

        Raises:
            StoreError: If another store (in this or another process) has the file open, or the
                file is not an SQLite database, is damaged, or is one of another schema version
                or of another program.
        """
        self.path = Path(path)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self._lock = filelock.FileLock(lock_path(self.path), timeout=0, thread_local=False)
        try:
            self._lock.acquire()
        except filelock.Timeout as exc:
            raise StoreError(
                f"the database {self.path} is in use by another VMP Studio server (it holds the lock "
                f"{self._lock.lock_file}); stop that server first, or give this one another file "
                "with --db"
            ) from exc
        self._engine = create_engine(f"sqlite:///{self.path}", connect_args={"check_same_thread": False})
        event.listen(self._engine, "connect", lambda connection, _record: _configure(connection, max_bytes))
        event.listen(self._engine, "begin", _on_begin)
        self._writer = self._engine.execution_options(**{_IMMEDIATE: True})
        self._read_sessions = sessionmaker(self._engine, expire_on_commit=False)
        self._write_sessions = sessionmaker(self._writer, expire_on_commit=False)
        self._write_lock = threading.Lock()
        try:
            self._check_integrity()
            self._prepare_schema()
        except SQLAlchemyError as exc:
            self.close()
            if "malformed" in str(exc):  # a damaged page met before quick_check could report it
                raise StoreError(self._damaged("database disk image is malformed")) from exc
            raise StoreError(f"cannot open the database {self.path}: {exc}") from exc
        except BaseException:
            self.close()
            raise

    def _check_integrity(self) -> None:
        """Refuses a damaged file (``PRAGMA quick_check``: page and index structure, not contents)."""
        with self._engine.connect() as connection:
            problems = [row[0] for row in connection.execute(text("PRAGMA quick_check"))]
        if problems != ["ok"]:
            found = "; ".join(" ".join(str(problem).split()) for problem in problems[:5])  # one line
            raise StoreError(self._damaged(f"PRAGMA quick_check: {found}"))

    def _damaged(self, finding: str) -> str:
        """The message refusing a damaged file, with what was found."""
        return (
            f"the database {self.path} is damaged ({finding}); restore it from a backup, or start "
            "with another --db file"
        )

    def _prepare_schema(self) -> None:
        """Creates, or checks and upgrades, the tables, then fails what a stopped server left running."""
        with self._write_lock, self._writer.begin() as connection:
            tables = inspect(connection).get_table_names()
            try:
                if not tables:
                    create_schema(connection)
                elif (old := upgrade_schema(connection, tables)) is not None:
                    logger.warning("upgraded %s from schema version %d to %d", self.path, old, SCHEMA_VERSION)
            except SchemaVersionError as exc:
                raise StoreError(
                    f"the database {self.path} has {exc}; use another --db file or remove this one"
                ) from exc
            with Session(connection) as session:
                recovered = fail_interrupted(session)
            for kind, ids in (("generalizers", recovered.generalizers), ("executions", recovered.executions)):
                if ids:
                    logger.warning("marked %s %s failed: the server stopped while they ran", kind, list(ids))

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
        """Closes all connections and releases the file's lock (do not use the store afterwards)."""
        self._engine.dispose()
        self._lock.release()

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
