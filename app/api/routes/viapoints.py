"""Via-points of a skill: add, change, delete, undo and redo, and let the planner place some
that avoid the scene's obstacles (each change re-plans the skill).

The routes are ``async``: a change runs in the thread pool once, and its small response is
validated on the event loop (a sync route would take a second hop for that); a read answered
from the service's cache takes no hop at all.
"""

from __future__ import annotations

from typing import Annotated

from fastapi import APIRouter, Path, Response
from fastapi.concurrency import run_in_threadpool

from app.api.deps import ENGINE_LANE, StudioDep
from app.api.routes.skills import SkillId
from app.api.schemas import (
    CONFLICT,
    MAX_ID,
    NOT_FOUND,
    AvoidanceIn,
    AvoidanceOut,
    ViaPointIn,
    ViaPointOut,
    ViaPointUpdate,
)
from app.service.views import ViaPointView
from app.skills import ViaPointRecord

router = APIRouter(
    prefix="/skills/{skill_id}/via-points", tags=["via-points"], responses={**NOT_FOUND, **CONFLICT}
)

ViaPointId = Annotated[int, Path(ge=1, le=MAX_ID, description="Via-point id")]


@router.get("", response_model=list[ViaPointOut], summary="A skill's via-points, from phase 1 to 0")
async def list_via_points(skill_id: SkillId, studio: StudioDep) -> list[ViaPointView]:
    cached = studio.skills.cached_via_points(skill_id)
    return cached if cached is not None else await run_in_threadpool(studio.skills.via_points, skill_id)


@router.post(
    "",
    dependencies=[ENGINE_LANE],
    response_model=ViaPointOut,
    status_code=201,
    summary="Add a via-point (replacing the one at the same phase)",
)
async def add_via_point(skill_id: SkillId, body: ViaPointIn, studio: StudioDep) -> ViaPointView:
    record = ViaPointRecord(
        phase=body.phase,
        position=None if body.position is None else tuple(body.position),
        orientation=body.orientation,
        position_sigma=body.position_sigma,
        orientation_sigma=body.orientation_sigma,
        mode=body.mode,
        source=body.source,
    )
    return await run_in_threadpool(studio.skills.add_via_point, skill_id, record)


@router.patch(
    "/{via_point_id}",
    dependencies=[ENGINE_LANE],
    response_model=ViaPointOut,
    summary="Change fields of a via-point",
)
async def update_via_point(
    skill_id: SkillId, via_point_id: ViaPointId, body: ViaPointUpdate, studio: StudioDep
) -> ViaPointView:
    changes = body.model_dump(exclude_unset=True)
    if changes.get("position") is not None:
        changes["position"] = tuple(changes["position"])
    return await run_in_threadpool(studio.skills.update_via_point, skill_id, via_point_id, **changes)


@router.delete("/{via_point_id}", dependencies=[ENGINE_LANE], status_code=204, summary="Delete a via-point")
async def delete_via_point(skill_id: SkillId, via_point_id: ViaPointId, studio: StudioDep) -> Response:
    await run_in_threadpool(studio.skills.delete_via_point, skill_id, via_point_id)
    return Response(status_code=204)


@router.post(
    "/undo",
    dependencies=[ENGINE_LANE],
    response_model=list[ViaPointOut],
    summary="Undo the last via-point change",
)
async def undo(skill_id: SkillId, studio: StudioDep) -> list[ViaPointView]:
    return await run_in_threadpool(studio.skills.undo, skill_id)


@router.post(
    "/redo",
    dependencies=[ENGINE_LANE],
    response_model=list[ViaPointOut],
    summary="Redo the change undone last",
)
async def redo(skill_id: SkillId, studio: StudioDep) -> list[ViaPointView]:
    return await run_in_threadpool(studio.skills.redo, skill_id)


@router.post(
    "/avoid-obstacles",
    dependencies=[ENGINE_LANE],
    response_model=AvoidanceOut,
    summary="Place via-points that keep the skill's motion clear of its scene's obstacles (one undo removes them)",
)
async def avoid_obstacles(skill_id: SkillId, body: AvoidanceIn, studio: StudioDep) -> AvoidanceOut:
    result = await run_in_threadpool(studio.avoidance.avoid, skill_id, body.margin)
    return AvoidanceOut.model_validate(result)
