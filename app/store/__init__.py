"""SQLite persistence of the studio: skills and everything attached to them.

The service layer opens sessions with :meth:`Store.transaction` (writes) and :meth:`Store.read`
and works on the ORM models directly, except for the frequent via-point changes, which go
through the Core statements of :mod:`app.store.via_point_rows`; a store locks its file, so one
server at a time uses it; arrays and saved directories are stored as bytes with
:func:`to_npy` / :func:`from_npy` and :func:`pack_directory` / :func:`unpack_directory`.
"""

from app.store.arrays import from_npy, pack_directory, to_npy, unpack_directory
from app.store.database import Store, StoreError, default_path, lock_path
from app.store.models import (
    SCHEMA_VERSION,
    Base,
    Demonstration,
    Execution,
    Generalizer,
    SchemaInfo,
    Skill,
    ViaPoint,
    ViaPointRevision,
)
from app.store.recovery import INTERRUPTED, INTERRUPTED_EXECUTION, Recovered

__all__ = [
    "INTERRUPTED",
    "INTERRUPTED_EXECUTION",
    "SCHEMA_VERSION",
    "Base",
    "Demonstration",
    "Execution",
    "Generalizer",
    "Recovered",
    "SchemaInfo",
    "Skill",
    "Store",
    "StoreError",
    "ViaPoint",
    "ViaPointRevision",
    "default_path",
    "from_npy",
    "lock_path",
    "pack_directory",
    "to_npy",
    "unpack_directory",
]
