"""Errors of the store."""

from __future__ import annotations

from vmp.exceptions import VmpError


class StoreError(VmpError):
    """The database or a stored value cannot be used (wrong schema version, corrupt bytes)."""


class LocationError(StoreError):
    """A ``--db`` value is neither a file path nor a PostgreSQL URL."""
