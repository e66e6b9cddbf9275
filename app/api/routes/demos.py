"""Demonstrations of a skill: JSON bodies and file uploads (.json, .csv, .npz; see :mod:`app.io.demos`).

An upload is one ``multipart/form-data`` part named ``file``. The whole request body may be at
most ``max_upload_bytes`` (413 otherwise, without reading further than the chunk that crosses the
limit).
"""

from __future__ import annotations

from pathlib import PurePath
from typing import Annotated

from fastapi import APIRouter, Depends, HTTPException, Path, Request, Response
from fastapi.exceptions import RequestValidationError
from pydantic import ValidationError
from starlette.concurrency import run_in_threadpool

from app.api.deps import ENGINE_LANE, SettingsDep, StudioDep, limit_body
from app.api.routes.skills import SkillId
from app.api.schemas import (
    MAX_ID,
    NOT_FOUND,
    DemonstrationDetail,
    DemonstrationOut,
    DemonstrationsIn,
    DemonstrationUpdate,
)
from app.io.demos import FORMATS, Demo, decode, demos_from_body, multipart_file
from app.service.views import DemonstrationView

router = APIRouter(
    prefix="/skills/{skill_id}/demonstrations", tags=["demonstrations"], responses={**NOT_FOUND}
)

DemoId = Annotated[int, Path(ge=1, le=MAX_ID, description="Demonstration id")]


@router.get("", response_model=list[DemonstrationOut], summary="A skill's demonstrations")
def list_demonstrations(skill_id: SkillId, studio: StudioDep) -> list[DemonstrationView]:
    return studio.skills.demonstrations(skill_id)


@router.post(
    "",
    dependencies=[Depends(limit_body), ENGINE_LANE],
    response_model=list[DemonstrationOut],
    status_code=201,
    summary="Add demonstrations (all or none)",
)
def add_demonstrations(
    skill_id: SkillId, body: DemonstrationsIn, studio: StudioDep
) -> list[DemonstrationView]:
    return studio.skills.add_demonstrations(skill_id, demos_from_body(body))


@router.post(
    "/upload",  # not in the engine lane: it reads a body that may stream slowly
    response_model=list[DemonstrationOut],
    status_code=201,
    summary="Upload demonstrations as a .json, .csv or .npz file",
    responses={413: {"description": "Body too large"}, 415: {"description": "Unknown file type"}},
    openapi_extra={
        "requestBody": {
            "required": True,
            "content": {
                "multipart/form-data": {
                    "schema": {
                        "type": "object",
                        "properties": {"file": {"type": "string", "format": "binary"}},
                        "required": ["file"],
                    }
                }
            },
        }
    },
)
async def upload_demonstrations(
    skill_id: SkillId, request: Request, studio: StudioDep, settings: SettingsDep
) -> list[DemonstrationView]:
    name, data = await multipart_file(request.headers, await _read_body(request), settings.max_upload_bytes)
    suffix = PurePath(name).suffix.lower()
    if suffix not in FORMATS:
        raise HTTPException(
            415, detail=f"unknown file type {suffix or name!r}; upload one of {list(FORMATS)}"
        )
    demos = await run_in_threadpool(_decode, name, data)
    return await run_in_threadpool(studio.skills.add_demonstrations, skill_id, demos)


@router.get("/{demo_id}", response_model=DemonstrationDetail, summary="One demonstration with its arrays")
def get_demonstration(skill_id: SkillId, demo_id: DemoId, studio: StudioDep) -> DemonstrationDetail:
    return DemonstrationDetail.of(studio.skills.demonstration(skill_id, demo_id))


@router.patch(
    "/{demo_id}",
    dependencies=[ENGINE_LANE],
    response_model=DemonstrationOut,
    summary="Exclude a demonstration from fitting, or include it",
)
def update_demonstration(
    skill_id: SkillId, demo_id: DemoId, body: DemonstrationUpdate, studio: StudioDep
) -> DemonstrationView:
    return studio.skills.set_excluded(skill_id, demo_id, body.excluded)


@router.delete("/{demo_id}", dependencies=[ENGINE_LANE], status_code=204, summary="Delete a demonstration")
def delete_demonstration(skill_id: SkillId, demo_id: DemoId, studio: StudioDep) -> Response:
    studio.skills.delete_demonstration(skill_id, demo_id)
    return Response(status_code=204)


async def _read_body(request: Request) -> bytes:
    """The multipart body (415 for another content type); :class:`app.api.limits.BodyLimit` has
    already refused a body over ``max_upload_bytes`` as it streamed."""
    content_type = request.headers.get("content-type", "").lower()
    if not content_type.startswith("multipart/form-data"):
        raise HTTPException(415, detail="send the file as multipart/form-data in a part named 'file'")
    return await request.body()


def _decode(name: str, data: bytes) -> list[Demo]:
    """The file's demonstrations; a JSON file's format errors keep FastAPI's 422 form (in the file)."""
    try:
        return decode(name, data)
    except ValidationError as error:
        raise RequestValidationError(
            [{**e, "loc": ("body", "file", *e["loc"])} for e in error.errors(include_url=False)]
        ) from error
