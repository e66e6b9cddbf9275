"""Skills: create, list, rename, delete, fit, executions and the generated trajectory."""

from __future__ import annotations

import json
from typing import Annotated, Any

from fastapi import APIRouter, Path, Response

from app.api.deps import StudioDep
from app.api.errors import finite_json
from app.api.schemas import (
    CONFLICT,
    MAX_ID,
    NOT_FOUND,
    ExecutionOut,
    GenerateIn,
    SkillCreate,
    SkillOut,
    SkillUpdate,
    TrajectoryOut,
)

router = APIRouter(prefix="/skills", tags=["skills"], responses={**NOT_FOUND, **CONFLICT})

SkillId = Annotated[int, Path(ge=1, le=MAX_ID, description="Skill id")]


@router.get("", response_model=list[SkillOut], summary="List the skills")
def list_skills(studio: StudioDep) -> Any:
    return studio.skills.all()


@router.post("", response_model=SkillOut, status_code=201, summary="Create an unfitted skill")
def create_skill(body: SkillCreate, studio: StudioDep) -> Any:
    config = body.config.model_dump(exclude_none=True)
    return studio.skills.create(body.name, config, scene=body.scene, arm=body.arm)


@router.get("/{skill_id}", response_model=SkillOut, summary="One skill")
def get_skill(skill_id: SkillId, studio: StudioDep) -> Any:
    return studio.skills.get(skill_id)


@router.patch("/{skill_id}", response_model=SkillOut, summary="Rename a skill or move it to a scene or arm")
def update_skill(skill_id: SkillId, body: SkillUpdate, studio: StudioDep) -> Any:
    return studio.skills.update(skill_id, name=body.name, scene=body.scene, arm=body.arm)


@router.delete("/{skill_id}", status_code=204, summary="Delete a skill with everything attached to it")
def delete_skill(skill_id: SkillId, studio: StudioDep) -> Response:
    studio.skills.delete(skill_id)
    return Response(status_code=204)


@router.post("/{skill_id}/fit", response_model=SkillOut, summary="(Re)learn from all demonstrations")
def fit_skill(skill_id: SkillId, studio: StudioDep) -> Any:
    return studio.skills.fit(skill_id)


@router.get(
    "/{skill_id}/executions", response_model=list[ExecutionOut], summary="Plays and replays of a skill"
)
def list_executions(skill_id: SkillId, studio: StudioDep) -> Any:
    return finite_json(studio.executions(skill_id))


#: Encoded responses of the generate route, by request, each with the service's cached mean list
#: it was encoded from: valid while the service returns that same list (it makes a new one when
#: the skill changes). Encoding ~3000 floats costs about 1 ms, more than everything else.
_ENCODED: dict[tuple[int, int, int, int, bool, str], tuple[object, bytes]] = {}
_MAX_ENCODED = 256


@router.post(
    "/{skill_id}/generate",
    response_model=TrajectoryOut,
    summary="The skill's trajectory through its via-points",
    description=(
        "Mean, standard deviation and samples at `n_steps` phases from 1 to 0; `positions` is the "
        "position part of the mean and, for a taskspace skill, `poses` the whole mean."
    ),
)
def generate(skill_id: SkillId, studio: StudioDep, body: GenerateIn | None = None) -> Response:
    # Lean on purpose (benchmarked): no response validation, the service's cached lists encoded
    # once with json.dumps.
    body = body or GenerateIn()
    result = studio.skills.generate(skill_id, body.n_steps, body.n_samples, body.seed, body.velocity)
    mean = result["mean"]
    key = (skill_id, body.n_steps, body.n_samples, body.seed, body.velocity, body.domain)
    cached = _ENCODED.get(key)
    if cached is not None and cached[0] is mean:
        return Response(cached[1], media_type="application/json")
    if studio.skills.config(skill_id).kind == "taskspace":
        result["positions"] = [row[:3] for row in mean]
        result["poses"] = mean
    else:
        result["positions"] = mean
    if body.velocity and body.domain == "phase":
        # d/dx = (dt/dx) d/dt = -T d/dt for the linear phase x = 1 - t / T (T = time at x = 0).
        factor = -result["time"][-1]
        result["velocity"] = [[factor * v for v in row] for row in result["velocity"]]
    content = json.dumps(result, allow_nan=False, separators=(",", ":")).encode()
    if len(_ENCODED) >= _MAX_ENCODED:
        _ENCODED.clear()
    _ENCODED[key] = (mean, content)
    return Response(content, media_type="application/json")
