"""The one place where errors become HTTP statuses.

NotFoundError -> 404, ConflictError -> 409, every other engine error (``VmpError``: shape,
config, via-point, non-finite, not fitted ...), a store error, and a ``ValueError`` escaping a
numpy conversion at the boundary -> 422, each as ``{"detail": str(error)}``. Request validation
errors keep FastAPI's 422 format; non-finite numbers a client sent (``NaN`` in a JSON text) are
echoed as strings ("NaN"), since a JSON response cannot carry them.
"""

from __future__ import annotations

import math
from typing import Any

from fastapi import FastAPI, Request
from fastapi.encoders import jsonable_encoder
from fastapi.exceptions import RequestValidationError
from fastapi.responses import JSONResponse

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


def install_error_handlers(app: FastAPI) -> None:
    """Map the service's exceptions and request validation errors to responses, for ``app``."""
    for cls in STATUSES:
        app.add_exception_handler(cls, service_error)
    app.add_exception_handler(RequestValidationError, validation_error)
