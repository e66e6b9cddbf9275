"""Demonstrations of a skill: JSON bodies and file uploads (.json, .csv, .npz).

An upload is one ``multipart/form-data`` part named ``file``. The whole request body may be at
most ``max_upload_bytes`` (413 otherwise, without reading further than the chunk that crosses the
limit). Formats:

- ``.json``: ``{"demonstrations": [{"name", "times", "values"}, ...]}``, as the JSON route;
- ``.csv``: a header row whose first column is ``t`` or ``time`` [s], the values in the other
  columns; one demonstration named after the file's stem;
- ``.npz`` (read without pickle): arrays ``times`` and ``values``, or ``t`` and ``y``.
"""

from __future__ import annotations

import csv
import io
import math
import zipfile
from collections.abc import AsyncGenerator
from pathlib import PurePath
from typing import Annotated, Any

import numpy as np
from fastapi import APIRouter, Depends, HTTPException, Path, Request, Response
from fastapi.exceptions import RequestValidationError
from pydantic import ValidationError
from starlette.concurrency import run_in_threadpool
from starlette.datastructures import UploadFile
from starlette.formparsers import MultiPartException, MultiPartParser

from app.api.deps import SettingsDep, StudioDep, body_too_large, limit_body
from app.api.routes.skills import SkillId
from app.api.schemas import MAX_ID, NOT_FOUND, DemonstrationDetail, DemonstrationOut, DemonstrationsIn
from app.service.skills import MAX_DEMO_STEPS
from vmp.exceptions import ShapeError

router = APIRouter(
    prefix="/skills/{skill_id}/demonstrations", tags=["demonstrations"], responses={**NOT_FOUND}
)

DemoId = Annotated[int, Path(ge=1, le=MAX_ID, description="Demonstration id")]
Demo = tuple[str, Any, Any]

#: File types an upload may have.
FORMATS = (".json", ".csv", ".npz")
#: Largest total uncompressed size of the arrays of an ``.npz`` upload (a zip can inflate).
MAX_NPZ_BYTES = MAX_DEMO_STEPS * 40 * 8


class UploadError(ShapeError):
    """A file that cannot be read as demonstrations (HTTP 422, through the error handlers)."""


@router.get("", response_model=list[DemonstrationOut], summary="A skill's demonstrations")
def list_demonstrations(skill_id: SkillId, studio: StudioDep) -> Any:
    return studio.skills.demonstrations(skill_id)


@router.post(
    "",
    response_model=list[DemonstrationOut],
    status_code=201,
    dependencies=[Depends(limit_body)],
    summary="Add demonstrations (all or none)",
)
def add_demonstrations(skill_id: SkillId, body: DemonstrationsIn, studio: StudioDep) -> Any:
    demos = [(d.name, d.times, d.values) for d in body.demonstrations]
    return studio.skills.add_demonstrations(skill_id, demos)


@router.post(
    "/upload",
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
) -> Any:
    name, data = await _read_upload(request, settings.max_upload_bytes)
    suffix = PurePath(name).suffix.lower()
    if suffix not in FORMATS:
        raise HTTPException(
            415, detail=f"unknown file type {suffix or name!r}; upload one of {list(FORMATS)}"
        )
    stem = PurePath(name).stem or "upload"
    return await run_in_threadpool(_store_upload, studio, skill_id, suffix, stem, data)


@router.get("/{demo_id}", response_model=DemonstrationDetail, summary="One demonstration with its arrays")
def get_demonstration(skill_id: SkillId, demo_id: DemoId, studio: StudioDep) -> Any:
    return studio.skills.demonstration(skill_id, demo_id)


@router.delete("/{demo_id}", status_code=204, summary="Delete a demonstration")
def delete_demonstration(skill_id: SkillId, demo_id: DemoId, studio: StudioDep) -> Response:
    studio.skills.delete_demonstration(skill_id, demo_id)
    return Response(status_code=204)


# ---------------------------------------------------------------------- reading an upload
async def _read_upload(request: Request, limit: int) -> tuple[str, bytes]:
    """The file name and bytes of the body's ``file`` part.

    A declared Content-Length over ``limit`` is refused before reading; otherwise the body is
    read chunk by chunk and refused at the first chunk that takes it past ``limit``.
    """
    content_type = request.headers.get("content-type", "").lower()
    if not content_type.startswith("multipart/form-data"):
        raise HTTPException(415, detail="send the file as multipart/form-data in a part named 'file'")
    length = request.headers.get("content-length", "")
    if length.isdigit() and int(length) > limit:
        raise body_too_large(limit)
    body = bytearray()
    async for chunk in request.stream():
        body += chunk
        if len(body) > limit:
            raise body_too_large(limit)

    async def replay() -> AsyncGenerator[bytes, None]:
        yield bytes(body)

    parser = MultiPartParser(request.headers, replay(), max_files=1, max_fields=10, max_part_size=limit)
    try:
        form = await parser.parse()
    except MultiPartException as error:
        raise UploadError(f"malformed multipart body: {error.message}") from error
    try:
        part = form.get("file")
        if not isinstance(part, UploadFile):
            raise UploadError("the multipart body has no file part named 'file'")
        return part.filename or "", await part.read()
    finally:
        await form.close()


def _store_upload(studio: Any, skill_id: int, suffix: str, stem: str, data: bytes) -> Any:
    if suffix == ".json":
        demos = _json_demos(data)
    elif suffix == ".csv":
        demos = [_csv_demo(stem, data)]
    else:
        demos = [_npz_demo(stem, data)]
    return studio.skills.add_demonstrations(skill_id, demos)


def _json_demos(data: bytes) -> list[Demo]:
    try:
        body = DemonstrationsIn.model_validate_json(data)
    except ValidationError as error:
        raise RequestValidationError(
            [{**e, "loc": ("body", "file", *e["loc"])} for e in error.errors(include_url=False)]
        ) from error
    return [(d.name, d.times, d.values) for d in body.demonstrations]


def _csv_demo(stem: str, data: bytes) -> Demo:
    try:
        text = data.decode("utf-8-sig")
    except UnicodeDecodeError as error:
        raise UploadError(f"the CSV file is not UTF-8 text: {error}") from error
    reader = csv.reader(io.StringIO(text, newline=""))
    header: list[str] | None = None
    times: list[float] = []
    rows: list[list[float]] = []
    while True:
        try:
            line = next(reader)
        except StopIteration:
            break
        except csv.Error as error:
            raise UploadError(f"line {reader.line_num}: {error}") from error
        number, cells = reader.line_num, [cell.strip() for cell in line]
        if not any(cells):
            continue  # a blank line
        if header is None:
            header = cells
            if header[0].lower() not in ("t", "time"):
                raise UploadError(
                    f"line {number}: the header's first column must be 't' or 'time' (seconds), "
                    f"got {header[0]!r}"
                )
            if len(header) < 2:
                raise UploadError(f"line {number}: the header names no value column after {header[0]!r}")
            continue
        if len(cells) != len(header):
            raise UploadError(f"line {number}: {len(cells)} columns, but the header has {len(header)}")
        values = [_csv_number(cell, number, column) for cell, column in zip(cells, header, strict=True)]
        times.append(values[0])
        rows.append(values[1:])
        if len(rows) > MAX_DEMO_STEPS:
            raise UploadError(f"line {number}: a demonstration has at most {MAX_DEMO_STEPS} samples")
    if header is None:
        raise UploadError("the CSV file is empty: it needs a header row ('t' or 'time', then the values)")
    if not rows:
        raise UploadError("the CSV file has a header but no rows of values")
    return stem, times, rows


def _csv_number(cell: str, line: int, column: str) -> float:
    try:
        value = float(cell)
    except ValueError:
        raise UploadError(f"line {line}, column {column!r}: {cell!r} is not a number") from None
    if not math.isfinite(value):
        raise UploadError(f"line {line}, column {column!r}: {cell!r} is not a finite number")
    return value


def _npz_demo(stem: str, data: bytes) -> Demo:
    try:
        with zipfile.ZipFile(io.BytesIO(data)) as archive:
            size = sum(info.file_size for info in archive.infolist())
        if size > MAX_NPZ_BYTES:
            raise UploadError(f"the .npz arrays take {size} bytes uncompressed; the limit is {MAX_NPZ_BYTES}")
        with np.load(io.BytesIO(data), allow_pickle=False) as archive:
            names = set(archive.files)
            for time_key, value_key in (("times", "values"), ("t", "y")):
                if {time_key, value_key} <= names:
                    return stem, _npz_array(archive, time_key), _npz_array(archive, value_key)
    except UploadError:
        raise
    except (OSError, ValueError, EOFError, zipfile.BadZipFile, KeyError) as error:
        raise UploadError(f"cannot read the .npz file: {error}") from error
    raise UploadError(
        f"the .npz file needs arrays 'times' and 'values' (or 't' and 'y'), it has {sorted(names)}"
    )


def _npz_array(archive: Any, key: str) -> np.ndarray:
    array = archive[key]
    if array.dtype.kind not in "iuf":
        raise UploadError(f"the .npz array {key!r} must hold real numbers, it holds {array.dtype}")
    return np.asarray(array, dtype=float)
