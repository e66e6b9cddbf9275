"""Errors of the studio's service layer (the API maps them to HTTP statuses in one place)."""

from __future__ import annotations

from vmp.exceptions import VmpError


class NotFoundError(VmpError, LookupError):
    """An id names nothing (HTTP 404)."""


class ConflictError(VmpError, RuntimeError):
    """The request is valid but not now, e.g. fitting a skill without demonstrations (HTTP 409)."""
