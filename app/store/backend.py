"""What differs between the databases a :class:`~app.store.Store` can use: SQLite or PostgreSQL."""

from __future__ import annotations

from abc import ABC, abstractmethod
from contextlib import AbstractContextManager

from sqlalchemy import Connection, Engine
from sqlalchemy.exc import SQLAlchemyError

from app.store.errors import StoreError


class Backend(ABC):
    """Opening, locking and transaction setup of one kind of database.

    Attributes:
        shared: Whether other studio processes may change the database while this one has it
            open (their changes must then be looked for, not assumed absent).
        reader: Engine of read sessions: each sees one consistent snapshot of the database.
        writer: Engine of write transactions.
    """

    shared: bool
    reader: Engine
    writer: Engine

    @abstractmethod
    def writing(self) -> AbstractContextManager[object]:
        """What a write transaction holds in this process around its whole life (SQLite: the
        one writer's lock; PostgreSQL: nothing, row locks order the writers)."""

    @abstractmethod
    def lock_schema(self, connection: Connection) -> None:
        """Inside the opening transaction: keeps other processes from preparing the schema meanwhile."""

    @abstractmethod
    def alone(self) -> bool:
        """Whether no other studio process has the database open (work found running is then
        left over from a stopped one)."""

    @abstractmethod
    def opened(self) -> None:
        """Called once the opening transaction has committed."""

    @abstractmethod
    def error(self, exc: SQLAlchemyError) -> StoreError:
        """The error refusing a database that could not be opened, naming it and what was found."""

    @abstractmethod
    def close(self) -> None:
        """Closes every connection and releases the locks held for the store's life."""
