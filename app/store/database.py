"""The studio's database: opening, schema check and sessions, on SQLite or PostgreSQL.

An SQLite file serves one studio process at a time (:mod:`app.store.sqlite`); a PostgreSQL
database serves several at once (:mod:`app.store.postgres`), which then look for each other's
changes (:attr:`Store.shared`). Opening creates or upgrades the schema
(:mod:`app.store.migrations`) and, when no other process has the database open, marks work a
stopped server left running as failed (:mod:`app.store.recovery`).

Writers go through :meth:`Store.transaction`, readers through :meth:`Store.read`, which sees
the database as of its first query.
"""

from __future__ import annotations

import logging
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from types import TracebackType

import platformdirs
from sqlalchemy.exc import SQLAlchemyError
from sqlalchemy.orm import Session, sessionmaker

from app.store.backend import Backend
from app.store.errors import StoreError
from app.store.location import parse_location
from app.store.migrations import SchemaVersionError, prepare_schema
from app.store.postgres import PostgresBackend
from app.store.recovery import fail_interrupted
from app.store.sqlite import SQLiteBackend

logger = logging.getLogger(__name__)


def default_path() -> Path:
    """Returns the database file used when none is given: ``studio.sqlite3`` in the user data dir."""
    return platformdirs.user_data_path("vmp-studio") / "studio.sqlite3"


class Store:
    """The studio database: an SQLite file or a PostgreSQL database.

    A new or empty database gets the tables at the newest schema revision in one transaction;
    an older one is upgraded, another program's or a newer one refused. Usable as a context
    manager that closes the store.

    Attributes:
        location: The database as given, parsed (its ``str`` hides a URL's password).
        path: The SQLite file, or None for PostgreSQL.
    """

    def __init__(self, location: str | Path, max_bytes: int | None = None) -> None:
        """Opens (creating if needed) the database at ``location``.

        Args:
            location: The SQLite file (missing parent directories are created) or a
                ``postgresql://`` URL.
            max_bytes: Largest size of an SQLite file in bytes (None: as large as the disk
                allows). A write beyond it fails as on a full disk ("database or disk is full")
                and changes nothing. PostgreSQL sizes are the server's business.

        Raises:
            StoreError: If ``location`` is neither a path nor a PostgreSQL URL, another store
                (in this or another process) has the SQLite file open, the database cannot be
                reached or is damaged, or it holds another program's tables or a newer schema.
        """
        self.location = parse_location(location)
        self.path = self.location.path
        self._backend: Backend
        if self.path is not None:
            self._backend = SQLiteBackend(self.path, max_bytes)
        elif max_bytes is not None:
            raise StoreError(
                f"max_bytes limits SQLite files only, not the PostgreSQL database {self.location}"
            )
        else:
            self._backend = PostgresBackend(self.location.url, str(self.location))
        self._read_sessions = sessionmaker(self._backend.reader, expire_on_commit=False)
        self._write_sessions = sessionmaker(self._backend.writer, expire_on_commit=False)
        try:
            self._prepare_schema()
            self._backend.opened()
        except SQLAlchemyError as exc:
            self.close()
            raise self._backend.error(exc) from exc
        except BaseException:
            self.close()
            raise

    @property
    def shared(self) -> bool:
        """Whether other studio processes may change the database meanwhile (PostgreSQL)."""
        return self._backend.shared

    def _prepare_schema(self) -> None:
        """Creates, or checks and upgrades, the tables, then fails what a stopped server left running."""
        with self._backend.writing(), self._backend.writer.begin() as connection:
            self._backend.lock_schema(connection)
            try:
                old = prepare_schema(connection)
            except SchemaVersionError as exc:
                raise StoreError(
                    f"the database {self.location} has {exc}; use another --db or remove this one"
                ) from exc
            if old is not None:
                logger.warning("upgraded %s from schema %s", self.location, old)
            if not self._backend.alone():
                return
            with Session(connection) as session:
                recovered = fail_interrupted(session)
            for kind, ids in (("generalizers", recovered.generalizers), ("executions", recovered.executions)):
                if ids:
                    logger.warning("marked %s %s failed: the server stopped while they ran", kind, list(ids))

    @contextmanager
    def transaction(self) -> Iterator[Session]:
        """Opens a session for writing (on SQLite one writer at a time).

        The session commits when the block ends and rolls back (re-raising) on any exception.
        Objects stay loaded after the commit (``expire_on_commit=False``); attributes not loaded
        by then cannot be lazy-loaded once the session is closed. Not reentrant: do not open a
        transaction inside another one in the same thread. On PostgreSQL, lock the rows a change
        depends on (``with_for_update``) before reading them.

        Yields:
            The session.
        """
        with self._backend.writing(), self._write_sessions.begin() as session:
            yield session

    @contextmanager
    def read(self) -> Iterator[Session]:
        """Opens a session for reading, concurrent with the writers and other readers.

        Every query of the session sees the database as of its first one. Nothing is committed:
        any change made in the session is rolled back when the block ends.

        Yields:
            The session.
        """
        with self._read_sessions() as session:
            try:
                yield session
            finally:
                session.rollback()

    def close(self) -> None:
        """Closes all connections and releases the database's locks (do not use the store afterwards)."""
        self._backend.close()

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
