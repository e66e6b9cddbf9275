"""Skills: create, list, rename, duplicate, delete, fit, executions, the generated trajectory and its
exports (task-space files, the arm's joint trajectory, ROS 2 MCAP)."""

from __future__ import annotations

from typing import Annotated

from fastapi import APIRouter, Path, Query, Response
from fastapi.responses import StreamingResponse

from app.api.deps import ENGINE_LANE, StudioDep
from app.api.downloads import attachment
from app.api.errors import finite_json
from app.api.schemas import (
    CONFLICT,
    MAX_ID,
    NOT_FOUND,
    ExecutionOut,
    ExportIn,
    GenerateIn,
    SkillCreate,
    SkillDuplicate,
    SkillOut,
    SkillUpdate,
    TrajectoryOut,
)
from app.io.trajectories import TrajectoryFormat, encode_trajectory, generated_json
from app.limits import MAX_OUTPUT_NUMBERS
from app.service.exports import MAX_RATE
from app.service.skills import MAX_STEPS
from app.service.views import SkillView

router = APIRouter(prefix="/skills", tags=["skills"], responses={**NOT_FOUND, **CONFLICT})

SkillId = Annotated[int, Path(ge=1, le=MAX_ID, description="Skill id")]


@router.get("", response_model=list[SkillOut], summary="List the skills")
def list_skills(studio: StudioDep) -> list[SkillView]:
    return studio.skills.all()


@router.post("", response_model=SkillOut, status_code=201, summary="Create an unfitted skill")
def create_skill(body: SkillCreate, studio: StudioDep) -> SkillView:
    config = body.config.model_dump(exclude_none=True)
    return studio.skills.create(body.name, config, scene=body.scene, arm=body.arm)


@router.get("/{skill_id}", response_model=SkillOut, summary="One skill")
def get_skill(skill_id: SkillId, studio: StudioDep) -> SkillView:
    return studio.skills.get(skill_id)


@router.patch("/{skill_id}", response_model=SkillOut, summary="Rename a skill or move it to a scene or arm")
def update_skill(skill_id: SkillId, body: SkillUpdate, studio: StudioDep) -> SkillView:
    return studio.skills.update(skill_id, name=body.name, scene=body.scene, arm=body.arm)


@router.post(
    "/{skill_id}/duplicate",
    dependencies=[ENGINE_LANE],
    response_model=SkillOut,
    status_code=201,
    summary="Copy a skill with its model, demonstrations and via-points under a new name",
)
def duplicate_skill(skill_id: SkillId, body: SkillDuplicate, studio: StudioDep) -> SkillView:
    return studio.skills.duplicate(skill_id, body.name)


@router.delete("/{skill_id}", status_code=204, summary="Delete a skill with everything attached to it")
def delete_skill(skill_id: SkillId, studio: StudioDep) -> Response:
    studio.skills.delete(skill_id)
    return Response(status_code=204)


@router.post(
    "/{skill_id}/fit",
    dependencies=[ENGINE_LANE],
    response_model=SkillOut,
    summary="(Re)learn from all demonstrations",
)
def fit_skill(skill_id: SkillId, studio: StudioDep) -> SkillView:
    return studio.skills.fit(skill_id)


@router.get(
    "/{skill_id}/executions", response_model=list[ExecutionOut], summary="Plays and replays of a skill"
)
def list_executions(skill_id: SkillId, studio: StudioDep) -> list[ExecutionOut]:
    return [
        ExecutionOut.model_validate(e).model_copy(update={"details": finite_json(e.details)})
        for e in studio.executions(skill_id)
    ]


#: Numbers above which a generated trajectory is streamed rather than sent as one body.
STREAMED_NUMBERS = 200_000


@router.post(
    "/{skill_id}/generate",
    dependencies=[ENGINE_LANE],
    response_model=TrajectoryOut,
    summary="The skill's trajectory through its via-points",
    description=(
        "Mean, standard deviation and samples at `n_steps` phases from 1 to 0; `positions` is the "
        "position part of the mean and, for a taskspace skill, `poses` the whole mean. One request "
        f"may produce at most n_steps * (n_samples + 1) * d = {MAX_OUTPUT_NUMBERS} numbers (d = 7 for "
        "a taskspace skill, else n_dims): a larger one is refused with 422."
    ),
)
def generate(skill_id: SkillId, studio: StudioDep, body: GenerateIn | None = None) -> Response:
    # Encoded directly (no response validation): the arrays are checked finite by the engine.
    body = body or GenerateIn()
    velocity = body.domain if body.velocity else None
    trajectory = studio.skills.generate(skill_id, body.n_steps, body.n_samples, body.seed, velocity)
    pieces = generated_json(trajectory)
    if trajectory.samples.size + trajectory.mean.size <= STREAMED_NUMBERS:
        return Response(b"".join(pieces), media_type="application/json")
    return StreamingResponse(pieces, media_type="application/json")  # encoded as it is sent


@router.get(
    "/{skill_id}/trajectory",
    dependencies=[ENGINE_LANE],
    summary="Download the generated motion as CSV, NPZ or JSON",
    description=(
        "Phase, time [s], mean, velocity per second and standard deviation at `steps` phases from "
        "1 to 0 (see `app.io.trajectories` for the columns), as an attachment."
    ),
    response_class=Response,
    responses={200: {"content": {"text/csv": {}, "application/octet-stream": {}, "application/json": {}}}},
)
def export_trajectory(
    skill_id: SkillId,
    studio: StudioDep,
    file_format: Annotated[TrajectoryFormat, Query(alias="format", description="File format")] = "csv",
    steps: Annotated[int, Query(ge=2, le=MAX_STEPS, description="Phases from 1 to 0")] = 101,
) -> Response:
    trajectory = studio.skills.generate(skill_id, steps, velocity="time")
    return attachment(encode_trajectory(trajectory, studio.skills.get(skill_id).name, file_format))


@router.get(
    "/{skill_id}/export",
    dependencies=[ENGINE_LANE],
    summary="Export the motion for a robot: task-space poses, joint trajectory or ROS 2 MCAP",
    description=(
        "The skill's mean (or one sample drawn with `seed`) at `rate` Hz over its duration (times 0, "
        "1/rate, ... and the duration), as task-space csv/npz/json, as the joint trajectory of the "
        "skill's arm (joints-csv/npz/json: IK of each pose within the joints' limits, velocities by "
        "finite differences, and a report of the worst forward-kinematics errors), or as ROS 2 MCAP "
        "(`/skill/pose` PoseStamped, `/skill/path` Path, `/skill/joint_trajectory` JointTrajectory and "
        f"`/skill/joint_states` JointState; quaternions x, y, z, w). `rate` lies in (0, {MAX_RATE:g}] Hz "
        f"and rate * duration may give at most {MAX_STEPS} poses (422 beyond). Joints and MCAP of a "
        "position skill (its values are not hand poses) are a 409. With joints, the IK report is also "
        "in the headers X-IK-Within-Tolerance and X-IK-Report."
    ),
    response_class=Response,
    responses={
        200: {
            "content": {
                "text/csv": {},
                "application/octet-stream": {},
                "application/json": {},
                "application/x-mcap": {},
            }
        }
    },
)
def export_motion(skill_id: SkillId, studio: StudioDep, query: Annotated[ExportIn, Query()]) -> Response:
    exported = studio.exports.export(skill_id, query.format, query.rate, query.kind, query.seed)
    headers = {}
    if exported.report is not None:
        headers["X-IK-Within-Tolerance"] = str(exported.report.within_tolerance).lower()
        headers["X-IK-Report"] = exported.report.summary()
    return attachment(exported.file, headers)
