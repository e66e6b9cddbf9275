"""An SQLite file: one studio process at a time, one writer at a time, readers on WAL snapshots.

Opening takes an exclusive OS lock on ``<file>.lock`` for the store's life (released on close,
and by the OS when the process dies), so a second server on the same file is refused instead of
serving stale caches, and checks the file (``PRAGMA quick_check``). Writers are serialized by a
lock and start with ``BEGIN IMMEDIATE``, so a write never fails half-way because another
connection wrote first; in WAL mode readers neither block nor wait for the writer and see the
database as of their first query.
"""

from __future__ import annotations

import sqlite3
import threading
from contextlib import AbstractContextManager
from pathlib import Path

import filelock
from sqlalchemy import Connection, create_engine, event, text
from sqlalchemy.exc import SQLAlchemyError

from app.store.backend import Backend
from app.store.errors import StoreError

_IMMEDIATE = "vmp_begin_immediate"  # execution option: begin with a write lock


def lock_path(path: Path) -> Path:
    """The sidecar file a store locks while it has ``path`` open: ``<path>.lock``."""
    return path.with_name(path.name + ".lock")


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


class SQLiteBackend(Backend):
    """The database in one SQLite file.

    Args:
        path: The file; missing parent directories are created.
        max_bytes: Largest size of the file in bytes (None: as large as the disk allows). A write
            beyond it fails as on a full disk ("database or disk is full") and changes nothing.

    Raises:
        StoreError: If another store (in this or another process) has the file open, or the file
            is damaged.
    """

    shared = False

    def __init__(self, path: Path, max_bytes: int | None) -> None:
        self.path = path
        path.parent.mkdir(parents=True, exist_ok=True)
        self._lock = filelock.FileLock(lock_path(path), timeout=0, thread_local=False)
        try:
            self._lock.acquire()
        except filelock.Timeout as exc:
            raise StoreError(
                f"the database {path} is in use by another VMP Studio server (it holds the lock "
                f"{self._lock.lock_file}); stop that server first, or give this one another file "
                "with --db"
            ) from exc
        self.reader = create_engine(f"sqlite:///{path}", connect_args={"check_same_thread": False})
        event.listen(self.reader, "connect", lambda connection, _record: _configure(connection, max_bytes))
        event.listen(self.reader, "begin", _on_begin)
        self.writer = self.reader.execution_options(**{_IMMEDIATE: True})
        self._write_lock = threading.Lock()
        try:
            self._check_integrity()
        except SQLAlchemyError as exc:
            self.close()
            raise self.error(exc) from exc
        except BaseException:
            self.close()
            raise

    def _check_integrity(self) -> None:
        """Refuses a damaged file (``PRAGMA quick_check``: page and index structure, not contents)."""
        with self.reader.connect() as connection:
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

    def writing(self) -> AbstractContextManager[object]:
        """The lock of the one writer (SQLite allows one at a time)."""
        return self._write_lock

    def lock_schema(self, connection: Connection) -> None:
        """Nothing to do: the file lock keeps other processes out."""

    def alone(self) -> bool:
        """Always: the file lock keeps other processes out."""
        return True

    def opened(self) -> None:
        """Nothing to do: the file lock stays until the store closes."""

    def error(self, exc: SQLAlchemyError) -> StoreError:
        """A damaged page met before quick_check could report it, or another failure to open."""
        if "malformed" in str(exc):
            return StoreError(self._damaged("database disk image is malformed"))
        return StoreError(f"cannot open the database {self.path}: {exc}")

    def close(self) -> None:
        """Closes all connections and releases the file's lock."""
        self.reader.dispose()
        self._lock.release()
