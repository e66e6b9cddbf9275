"""Where the store lives: an SQLite file (a path) or a PostgreSQL database (a ``postgresql://`` URL)."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from sqlalchemy.engine import URL, make_url
from sqlalchemy.exc import ArgumentError

from app.store.errors import LocationError

#: URL schemes of a PostgreSQL database; all are opened with the psycopg (3) driver.
POSTGRES_SCHEMES = ("postgresql", "postgres", "postgresql+psycopg")
_DRIVER = "postgresql+psycopg"
_FORM = "postgresql://[USER[:PASSWORD]@]HOST[:PORT]/DATABASE (or ?host=SOCKET_DIR)"


@dataclass(frozen=True)
class Location:
    """A parsed ``--db`` value.

    Attributes:
        path: The SQLite file, or None for a PostgreSQL database.
        url: The SQLAlchemy URL to connect to (``sqlite:///<path>`` or ``postgresql+psycopg://...``).
    """

    path: Path | None
    url: URL

    def __str__(self) -> str:
        """The file, or the URL with its password hidden (safe to log)."""
        return str(self.path) if self.path is not None else self.url.render_as_string(hide_password=True)


def parse_location(value: str | Path) -> Location:
    """Reads a ``--db`` value: a PostgreSQL URL, or else the path of an SQLite file.

    Raises:
        LocationError: If ``value`` has another URL scheme (``mysql://``, ``sqlite://``, ...) or
            is a PostgreSQL URL without a database name.
    """
    if isinstance(value, Path) or "://" not in value:
        path = Path(value)
        return Location(path, URL.create("sqlite", database=str(path)))
    scheme = value.split("://", 1)[0]
    if scheme not in POSTGRES_SCHEMES:
        raise LocationError(
            f"--db {scheme}://... is not supported: give the path of an SQLite file or a PostgreSQL "
            f"URL {_FORM} (schemes {', '.join(POSTGRES_SCHEMES)})"
        )
    try:
        url = make_url(value).set(drivername=_DRIVER)
    except ArgumentError as exc:
        raise LocationError(f"--db is not a valid PostgreSQL URL ({exc}); the form is {_FORM}") from exc
    if not url.database:
        shown = url.render_as_string(hide_password=True)
        raise LocationError(f"--db {shown} names no database; the form is {_FORM}")
    return Location(None, url)
