"""Dependencies of the routes: the studio, the settings, the bearer token, the body limit and
the engine lane.

The dependencies are ``async`` (they only read ``app.state``), so resolving them never costs a
hop through the thread pool.
"""

from __future__ import annotations

import hmac
from collections.abc import AsyncIterator
from typing import Annotated

from fastapi import Depends, HTTPException, Request
from fastapi.security import HTTPAuthorizationCredentials, HTTPBearer

from app.service import Studio
from app.settings import Settings

bearer = HTTPBearer(
    auto_error=False,
    description="Needed when the studio runs with --token: 'Authorization: Bearer <token>'.",
)


async def get_settings(request: Request) -> Settings:
    """The settings the app was created with."""
    settings: Settings = request.app.state.settings
    return settings


async def get_studio(request: Request) -> Studio:
    """The studio the app's lifespan opened (503 outside of it)."""
    studio: Studio | None = getattr(request.app.state, "studio", None)
    if studio is None:
        raise HTTPException(503, detail="the studio is not running (the app's lifespan has not started)")
    return studio


SettingsDep = Annotated[Settings, Depends(get_settings)]
StudioDep = Annotated[Studio, Depends(get_studio)]


async def require_token(
    settings: SettingsDep,
    credentials: Annotated[HTTPAuthorizationCredentials | None, Depends(bearer)],
) -> None:
    """With ``settings.token`` set, the request must carry ``Authorization: Bearer <token>`` (else 401)."""
    if not settings.token:
        return
    if credentials is None:
        raise HTTPException(
            401,
            detail="missing credentials: send 'Authorization: Bearer <token>'",
            headers={"WWW-Authenticate": "Bearer"},
        )
    if not hmac.compare_digest(credentials.credentials.encode(), settings.token.encode()):
        raise HTTPException(401, detail="invalid token", headers={"WWW-Authenticate": "Bearer"})


async def limit_body(request: Request, settings: SettingsDep) -> None:
    """413 when the declared body is larger than ``settings.max_upload_bytes``."""
    length = request.headers.get("content-length")
    if length is not None and length.isdigit() and int(length) > settings.max_upload_bytes:
        raise body_too_large(settings.max_upload_bytes)


def body_too_large(limit: int) -> HTTPException:
    """The 413 of a body over ``limit`` bytes."""
    return HTTPException(413, detail=f"the request body is larger than the limit of {limit} bytes")


#: Requests doing engine work (re-planning, sampling, fitting, store writes) at the same time.
ENGINE_LANE_WIDTH = 1


async def _engine_work() -> AsyncIterator[None]:
    yield


#: The engine lane: routes that compute take a place in it for as long as their function runs;
#: the others (reads from caches, simulation commands, jobs) do not wait for it. Engine work
#: holds the interpreter lock, so threads running it side by side only share one core and
#: stretch every request they slice; queued one after another, the same requests end sooner
#: on average and the slowest much sooner (``vmp-studio bench studio``: mixed-load p99).
#: Waiting for a place costs no worker thread. One object, so every route shares the limit.
ENGINE_LANE = Depends(_engine_work, scope="function", max_concurrency=ENGINE_LANE_WIDTH)
