"""What the migrations ask of the database as it is."""

from __future__ import annotations

from sqlalchemy import Connection, inspect


def columns(connection: Connection, table: str) -> set[str]:
    """The names of the columns ``table`` has in the database."""
    return {column["name"] for column in inspect(connection).get_columns(table)}
