"""The landing page, the favicon, and what the studio is (health, version, the 3D studio's URL)."""

from __future__ import annotations

import ipaddress
from typing import Any

from fastapi import APIRouter, Request, Response
from fastapi.responses import FileResponse

from app.api.deps import SettingsDep, StudioDep
from app.api.schemas import Health, StudioInfo
from app.resources import STATIC

router = APIRouter(include_in_schema=False)
info_router = APIRouter(tags=["studio"])


@router.get("/")
def index() -> FileResponse:
    return FileResponse(STATIC / "index.html", media_type="text/html")


@router.get("/favicon.ico")
def favicon() -> Response:
    return Response(status_code=204)


@info_router.get("/health", response_model=Health, summary="Liveness")
async def health() -> Any:
    return {"status": "ok"}


@info_router.get("/studio", response_model=StudioInfo, summary="The 3D studio's URL, the scene, the version")
async def studio_info(request: Request, studio: StudioDep, settings: SettingsDep) -> Any:
    front = getattr(request.app.state, "front", None)
    viser_url = None
    if front is not None:
        viser_url = f"http://{_browser_host(settings.viser_host, request)}:{front.port}"
    scene = studio.simulation().scene_name if studio.has_simulation else settings.scene
    return {"viser_url": viser_url, "scene": scene, "version": request.app.version}


def _browser_host(host: str, request: Request) -> str:
    """The host a browser reaches the 3D studio at: a wildcard address means this request's host."""
    try:
        address = ipaddress.ip_address(host)
    except ValueError:
        return host
    if address.is_unspecified:
        host = request.url.hostname or "127.0.0.1"
        try:
            address = ipaddress.ip_address(host)
        except ValueError:
            return host
    return f"[{address}]" if address.version == 6 else str(address)
