"""Persistence of the studio, in an SQLite file or a shared PostgreSQL database: skills and
everything attached to them.

The service layer opens sessions with :meth:`Store.transaction` (writes) and :meth:`Store.read`
and works on the ORM models directly, except for the frequent via-point changes, which go
through the Core statements of :mod:`app.store.via_point_rows`. A store locks an SQLite file, so
one server at a time uses it, while several may share a PostgreSQL database. Arrays and saved
directories are stored as bytes with :func:`to_npy` / :func:`from_npy` and
:func:`pack_directory` / :func:`unpack_directory`.
"""

from app.store.arrays import from_npy, pack_directory, to_npy, unpack_directory
from app.store.database import Store, default_path
from app.store.errors import LocationError, StoreError
from app.store.location import Location, parse_location
from app.store.migrations import head
from app.store.models import (
    Base,
    Demonstration,
    Execution,
    Generalizer,
    Skill,
    ViaPoint,
    ViaPointRevision,
)
from app.store.recovery import INTERRUPTED, INTERRUPTED_EXECUTION, Recovered
from app.store.sqlite import lock_path

__all__ = [
    "INTERRUPTED",
    "INTERRUPTED_EXECUTION",
    "Base",
    "Demonstration",
    "Execution",
    "Generalizer",
    "Location",
    "LocationError",
    "Recovered",
    "Skill",
    "Store",
    "StoreError",
    "ViaPoint",
    "ViaPointRevision",
    "default_path",
    "from_npy",
    "head",
    "lock_path",
    "pack_directory",
    "parse_location",
    "to_npy",
    "unpack_directory",
]
