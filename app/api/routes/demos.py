"""Demonstrations of a skill: JSON bodies and file uploads (.json, .csv, .npz; see :mod:`app.io.demos`),
and recordings (.mcap, a .zip of a LeRobot dataset; see :mod:`app.io.recordings`).

An upload is one ``multipart/form-data`` part named ``file``. The whole request body may be at
most ``max_upload_bytes`` (413 otherwise, without reading further than the chunk that crosses the
limit). What to take from a recording is given as query parameters, mapped onto
:class:`~app.io.recordings.RecordingOptions`.
"""

from __future__ import annotations

from pathlib import PurePath
from typing import Annotated

from fastapi import APIRouter, Depends, HTTPException, Path, Query, Request, Response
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
from app.io.demos import Demo, demos_from_body, multipart_file
from app.io.recordings import UPLOAD_FORMATS, RecordingOptions, decode_upload
from app.service.views import DemonstrationView

#: ``SCENE:ARM`` of a bundled scene (``reach:right``, ``aloha/reach:left``).
SCENE_ARM = r"^(?:[a-z][a-z0-9_]*/)?[a-z][a-z0-9_]*:\w+$"

router = APIRouter(
    prefix="/skills/{skill_id}/demonstrations", tags=["demonstrations"], responses={**NOT_FOUND}
)

DemoId = Annotated[int, Path(ge=1, le=MAX_ID, description="Demonstration id")]

UPLOAD_DESCRIPTION = """One `multipart/form-data` part named `file`, whose suffix says the format:

- `.json`, `.csv`, `.npz`: demonstration files (no query parameters);
- `.mcap`: a ROS 2 recording with `geometry_msgs/msg/PoseStamped` topics (poses
  [x, y, z, qw, qx, qy, qz]) or `sensor_msgs/msg/JointState` topics (joint positions); pick
  with `topic`, `segment`, `joints`, `time_base`, `forward_kinematics`;
- `.zip`: a LeRobot v3 dataset's directory zipped (`meta/info.json`, `meta/episodes/`,
  `data/`; videos are never inflated), one demonstration per episode; pick with `column`,
  `episodes`, `time_base`, `forward_kinematics`.

All demonstrations are added or none (422 naming the file, episode, column or topic at fault).
"""


def recording_options(
    column: Annotated[
        list[str] | None,
        Query(
            description="LeRobot: a feature column, optionally some elements by index, slice or "
            "info.json name: `observation.state`, `action[0:3]`, `observation.state[x,y,z]`; "
            "repeat it to put columns side by side. Default: `observation.state`."
        ),
    ] = None,
    episodes: Annotated[
        str | None,
        Query(description="LeRobot: episode indices and inclusive ranges, `0,3,5-9`. Default: all."),
    ] = None,
    time_base: Annotated[
        str | None,
        Query(
            description="LeRobot: `timestamp` (default) or `frame` (frame_index / fps). "
            "ROS: `header` (header stamps, default) or `log` (log time)."
        ),
    ] = None,
    topic: Annotated[
        str | None,
        Query(
            description="ROS: the PoseStamped or JointState topic. Default: the recording's only such topic."
        ),
    ] = None,
    segment: Annotated[
        list[str] | None,
        Query(
            description="ROS: `START:END` in seconds after the recording's start (log time, both ends "
            "included, either side may be empty); repeat it for one demonstration per segment. "
            "Default: the whole recording."
        ),
    ] = None,
    joints: Annotated[
        str | None,
        Query(
            description="ROS JointState: joint names in column order, `shoulder,elbow`. Default: all, as recorded."
        ),
    ] = None,
    forward_kinematics: Annotated[
        str | None,
        Query(
            pattern=SCENE_ARM,
            description="`SCENE:ARM` (e.g. `reach:right`), a bundled scene by name: joint positions become "
            "that arm's hand poses by MuJoCo forward kinematics (columns: the arm's joints in robot.toml order).",
        ),
    ] = None,
    joint_space: Annotated[
        str | None,
        Query(
            pattern=SCENE_ARM,
            description="`SCENE:ARM`: joint positions stay joint angles (a position skill over the arm's joints), "
            "each checked against its joint's range (columns as for `forward_kinematics`).",
        ),
    ] = None,
) -> RecordingOptions:
    """What to take from an uploaded recording (RecordingError, 422, for a malformed value)."""
    return RecordingOptions.parse(
        column or (), episodes, time_base, topic, segment or (), joints, forward_kinematics, joint_space
    )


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
    summary="Upload demonstrations: a .json, .csv or .npz file, an .mcap recording or a zipped LeRobot dataset",
    description=UPLOAD_DESCRIPTION,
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
    skill_id: SkillId,
    request: Request,
    studio: StudioDep,
    settings: SettingsDep,
    options: Annotated[RecordingOptions, Depends(recording_options)],
) -> list[DemonstrationView]:
    name, data = await multipart_file(request.headers, await _read_body(request), settings.max_upload_bytes)
    suffix = PurePath(name).suffix.lower()
    if suffix not in UPLOAD_FORMATS:
        raise HTTPException(
            415, detail=f"unknown file type {suffix or name!r}; upload one of {list(UPLOAD_FORMATS)}"
        )
    demos = await run_in_threadpool(_decode, name, data, options)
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


def _decode(name: str, data: bytes, options: RecordingOptions) -> list[Demo]:
    """The file's demonstrations; a JSON file's format errors keep FastAPI's 422 form (in the file)."""
    try:
        return decode_upload(name, data, options)
    except ValidationError as error:
        raise RequestValidationError(
            [{**e, "loc": ("body", "file", *e["loc"])} for e in error.errors(include_url=False)]
        ) from error
