"""The one place where errors become HTTP statuses.

NotFoundError -> 404, ConflictError -> 409, every other engine error (``VmpError``: shape,
config, via-point, non-finite, not fitted ...), a store error, and a ``ValueError`` escaping a
numpy conversion at the boundary -> 422, each as ``{"detail": str(error)}`` (:class:`ErrorMessage`).
Request validation errors keep FastAPI's 422 format (``detail``: a list of ``{loc, msg, type}``);
non-finite numbers a client sent (``NaN`` in a JSON text) are echoed as strings ("NaN"), since a
JSON response cannot carry them. The OpenAPI document declares both 422 shapes.

Storage failures become 5xx with a message instead of a bare 500: a full disk (or the store's
size cap) -> 507, a locked, unreadable or damaged database -> 503; the failed write changed
nothing (its transaction rolled back).
"""

from __future__ import annotations

import math
from typing import Any

from fastapi import FastAPI, Request
from fastapi.encoders import jsonable_encoder
from fastapi.exceptions import RequestValidationError
from fastapi.responses import JSONResponse
from pydantic import BaseModel
from sqlalchemy.exc import DBAPIError

from app.errors import ConflictError, NotFoundError
from app.store import StoreError
from vmp.exceptions import VmpError

#: Service exceptions and their statuses (the most specific class wins: Starlette walks the MRO).
STATUSES: dict[type[Exception], int] = {
    NotFoundError: 404,
    ConflictError: 409,
    StoreError: 422,
    VmpError: 422,
    ValueError: 422,
}


class ErrorMessage(BaseModel):
    """The body of every error but request validation: what went wrong, in one sentence."""

    detail: str


#: Messages of SQLite errors (lower case) and the status and explanation each becomes.
STORAGE_ERRORS: tuple[tuple[str, int, str], ...] = (
    (
        "database or disk is full",
        507,
        "the skill store is full (no space left on the disk or over its size limit)",
    ),
    ("database is locked", 503, "the skill store is busy (locked by another connection)"),
    ("malformed", 503, "the skill store file is damaged"),
    ("not a database", 503, "the skill store file is damaged"),
    ("disk i/o error", 503, "the skill store cannot be read or written (disk I/O error)"),
    ("unable to open", 503, "the skill store file cannot be opened"),
)


def finite_json(value: Any, named: bool = False) -> Any:
    """``value`` with every non-finite float replaced: by None, or with ``named`` by its name
    ("NaN", "Infinity", "-Infinity"), so that a JSON response can carry it."""
    if isinstance(value, float):
        if math.isfinite(value):
            return value
        if not named:
            return None
        return "NaN" if math.isnan(value) else ("Infinity" if value > 0 else "-Infinity")
    if isinstance(value, dict):
        return {key: finite_json(item, named) for key, item in value.items()}
    if isinstance(value, (list, tuple)):
        return [finite_json(item, named) for item in value]
    return value


async def service_error(request: Request, error: Exception) -> JSONResponse:
    """``{"detail": str(error)}`` with the status of the error's class."""
    status = next((STATUSES[cls] for cls in type(error).__mro__ if cls in STATUSES), 422)
    return JSONResponse({"detail": str(error)}, status_code=status)


async def validation_error(request: Request, error: Exception) -> JSONResponse:
    """FastAPI's 422 body, safe for inputs that JSON cannot carry (NaN, Infinity)."""
    assert isinstance(error, RequestValidationError)
    return JSONResponse(
        {"detail": finite_json(jsonable_encoder(error.errors()), named=True)}, status_code=422
    )


def storage_status(error: DBAPIError) -> tuple[int, str]:
    """The status and message of a database failure: 507 for a full disk, 503 for the rest."""
    message = str(error.orig).lower()
    status, what = next(
        ((status, what) for text, status, what in STORAGE_ERRORS if text in message),
        (503, "the skill store failed"),
    )
    return status, f"{what}: {error.orig}; nothing was changed by this request"


async def storage_error(request: Request, error: Exception) -> JSONResponse:
    """``{"detail": ...}`` with the status of :func:`storage_status`."""
    assert isinstance(error, DBAPIError)
    status, detail = storage_status(error)
    return JSONResponse({"detail": detail}, status_code=status)


def install_error_handlers(app: FastAPI) -> None:
    """Map the service's exceptions and request validation errors to responses, for ``app``.

    Also declares the error bodies in ``app``'s OpenAPI document: every operation may answer
    413 (body too large), 422 (either shape), 503 and 507 (storage) with them.
    """
    for cls in STATUSES:
        app.add_exception_handler(cls, service_error)
    app.add_exception_handler(RequestValidationError, validation_error)
    app.add_exception_handler(DBAPIError, storage_error)
    generate = app.openapi

    def openapi() -> dict[str, Any]:
        if app.openapi_schema is None:
            document_errors(generate())
        return app.openapi_schema or {}

    app.openapi = openapi  # type: ignore[method-assign]


def document_errors(schema: dict[str, Any]) -> None:
    """Adds :class:`ErrorMessage` responses to every operation of an OpenAPI ``schema``, in place."""
    schemas = schema.setdefault("components", {}).setdefault("schemas", {})
    schemas["ErrorMessage"] = ErrorMessage.model_json_schema()
    message = {"$ref": "#/components/schemas/ErrorMessage"}
    for operations in schema.get("paths", {}).values():
        for operation in operations.values():
            responses = operation.setdefault("responses", {})
            if "anyOf" in responses.get("422", {}).get("content", {}).get("application/json", {}).get(
                "schema", {}
            ):
                continue  # documented already
            if "422" in responses:
                validation = responses["422"]["content"]["application/json"]["schema"]
                responses["422"]["content"]["application/json"]["schema"] = {"anyOf": [validation, message]}
                responses["422"]["description"] = "Invalid request, or values the engine refuses"
            else:
                responses["422"] = _response("Values the engine refuses", message)
            responses.setdefault("413", _response("Request body over the size limit", message))
            responses.setdefault("503", _response("Skill store unavailable or damaged", message))
            responses.setdefault("507", _response("Skill store full", message))


def _response(description: str, schema: dict[str, str]) -> dict[str, Any]:
    return {"description": description, "content": {"application/json": {"schema": schema}}}
