"""A PostgreSQL database shared by several studio processes.

Writers use ordinary READ COMMITTED transactions and lock the rows they change (the service
takes ``SELECT ... FOR UPDATE`` on a skill's row before changing it); readers see one snapshot
per session (REPEATABLE READ), as SQLite's WAL readers do.

Two advisory locks coordinate the processes: a transaction lock around preparing the schema, so
two processes starting at once never both create or upgrade it, and a presence lock that every
open store holds (shared) for its life. A store that gets the presence lock exclusively at
opening is alone: only then is work found running left over from stopped processes.
"""

from __future__ import annotations

from contextlib import AbstractContextManager, nullcontext

from sqlalchemy import URL, Connection, create_engine, text
from sqlalchemy.exc import SQLAlchemyError

from app.store.backend import Backend
from app.store.errors import StoreError

#: Keys of the advisory locks (any 64-bit numbers no other program on the database uses).
SCHEMA_LOCK = 0x766D_7001
PRESENCE_LOCK = 0x766D_7002


class PostgresBackend(Backend):
    """The database at a PostgreSQL URL, opened with psycopg 3.

    Args:
        url: ``postgresql+psycopg://...`` with a database name.
        shown: The URL without its password, for messages.

    Raises:
        StoreError: If the server cannot be reached or refuses the connection.
    """

    shared = True

    def __init__(self, url: URL, shown: str) -> None:
        self.shown = shown
        self.writer = create_engine(url)
        self.reader = self.writer.execution_options(isolation_level="REPEATABLE READ")
        try:
            self._presence = self.writer.connect().execution_options(isolation_level="AUTOCOMMIT")
        except SQLAlchemyError as exc:
            self.writer.dispose()
            raise self.error(exc) from exc
        try:
            self._alone = bool(self._presence.scalar(text(f"SELECT pg_try_advisory_lock({PRESENCE_LOCK})")))
            if not self._alone:
                self._presence.execute(text(f"SELECT pg_advisory_lock_shared({PRESENCE_LOCK})"))
        except SQLAlchemyError as exc:
            self.close()
            raise self.error(exc) from exc

    def writing(self) -> AbstractContextManager[object]:
        """Nothing: row locks order the writers, of this process and of others."""
        return nullcontext()

    def lock_schema(self, connection: Connection) -> None:
        """Waits for any other process preparing the schema; released when the transaction ends."""
        connection.execute(text(f"SELECT pg_advisory_xact_lock({SCHEMA_LOCK})"))

    def alone(self) -> bool:
        """Whether this store got the presence lock exclusively at opening."""
        return self._alone

    def opened(self) -> None:
        """Trades an exclusive presence lock for a shared one, so other processes may open too."""
        if self._alone:
            self._presence.execute(text(f"SELECT pg_advisory_lock_shared({PRESENCE_LOCK})"))
            self._presence.execute(text(f"SELECT pg_advisory_unlock({PRESENCE_LOCK})"))

    def error(self, exc: SQLAlchemyError) -> StoreError:
        """The server's or driver's reason, with the URL (without password)."""
        reason = " ".join(str(getattr(exc, "orig", None) or exc).split())
        return StoreError(f"cannot open the database {self.shown}: {reason}")

    def close(self) -> None:
        """Closes every connection; the server then releases the presence lock."""
        self._presence.close()
        self.writer.dispose()
