"""Demonstrations from files: JSON, CSV and NPZ (read without pickle), as (name, times, values).

Formats:

- ``.json``: ``{"demonstrations": [{"name", "times", "values"}, ...]}`` (the REST body);
- ``.csv``: a header row whose first column is ``t`` or ``time`` [s], the values in the other
  columns; one demonstration named after the file's stem;
- ``.npz``: arrays ``times`` and ``values`` (or ``t`` and ``y``); each member's ``.npy`` header
  (shape, dtype) is checked against :data:`MAX_NPZ_BYTES` before anything is read, and a member
  must hold exactly the bytes its header declares.

An upload's ``multipart/form-data`` body is unpacked by :func:`multipart_file`. Errors are
:class:`DemoFileError` (a ShapeError, so HTTP 422) naming the file, the line or the
member, and the limit; a JSON file that does not match the format raises pydantic's
ValidationError (locations inside the file).
"""

from __future__ import annotations

import csv
import io
import math
import zipfile
from collections.abc import AsyncGenerator, Sequence
from pathlib import PurePath
from typing import IO, Annotated

import numpy as np
from numpy.lib import format as npy_format
from pydantic import BaseModel, ConfigDict, Field
from starlette.datastructures import Headers, UploadFile
from starlette.formparsers import MultiPartException, MultiPartParser

from app.limits import MAX_ABS_TIME, MAX_ABS_VALUE, MAX_DEMO_STEPS, MAX_DURATION, MIN_TIME_STEP
from vmp.exceptions import ShapeError

#: File types that hold demonstrations.
FORMATS = (".json", ".csv", ".npz")
#: Most bytes the arrays of one ``.npz`` file may declare (a zip can inflate): 40 columns of
#: the longest demonstration, as float64.
MAX_NPZ_BYTES = MAX_DEMO_STEPS * 40 * 8
#: Array names of an ``.npz`` file: (times, values) pairs, tried in order.
NPZ_KEYS = (("times", "values"), ("t", "y"))


#: A time stamp in [s] and a value (m, rad or the skill's units), within the studio's limits.
Time = Annotated[float, Field(ge=-MAX_ABS_TIME, le=MAX_ABS_TIME, allow_inf_nan=False)]
Value = Annotated[float, Field(ge=-MAX_ABS_VALUE, le=MAX_ABS_VALUE, allow_inf_nan=False)]


class DemoFileError(ShapeError):
    """A file that cannot be read as demonstrations."""


class DemonstrationIn(BaseModel):
    """One demonstration: ``name``, (n,) ``times`` [s], (n, d) ``values``."""

    model_config = ConfigDict(extra="forbid")

    name: Annotated[str, Field(min_length=1, max_length=100, pattern=r"\S", description="Not blank")]
    times: list[Time] = Field(
        max_length=MAX_DEMO_STEPS,
        description=f"(n,) time stamps in [s], strictly increasing, steps >= {MIN_TIME_STEP:g} s, "
        f"lasting at most {MAX_DURATION:g} s",
    )
    values: list[list[Value]] = Field(
        max_length=MAX_DEMO_STEPS, description="(n, d) values: d = 7 (pose) for taskspace, else n_dims"
    )


class DemonstrationsIn(BaseModel):
    """The JSON format: a list of demonstrations."""

    model_config = ConfigDict(extra="forbid")

    demonstrations: list[DemonstrationIn] = Field(min_length=1, max_length=1000)


#: A decoded demonstration: name, (n,) times in [s], (n, d) values.
Demo = tuple[str, np.ndarray, np.ndarray]


def decode(filename: str, data: bytes) -> list[Demo]:
    """The demonstrations in the file ``filename`` (its suffix says the format) holding ``data``.

    Raises:
        DemoFileError: Unknown suffix, or the bytes do not hold demonstrations.
        pydantic.ValidationError: A JSON file that does not match the format.
    """
    path = PurePath(filename)
    suffix, stem = path.suffix.lower(), path.stem or "upload"
    if suffix == ".json":
        return from_json(data)
    if suffix == ".csv":
        return [from_csv(stem, data)]
    if suffix == ".npz":
        return [from_npz(stem, data, filename)]
    raise DemoFileError(f"unknown file type {suffix or filename!r}; use one of {list(FORMATS)}")


def demos_from_body(body: DemonstrationsIn) -> list[Demo]:
    """The demonstrations of a parsed JSON body, as arrays."""
    return [(d.name, np.asarray(d.times, dtype=float), _matrix(d.values)) for d in body.demonstrations]


def from_json(data: bytes) -> list[Demo]:
    """Demonstrations of a ``.json`` file."""
    return demos_from_body(DemonstrationsIn.model_validate_json(data))


def from_csv(stem: str, data: bytes) -> Demo:
    """The one demonstration of a ``.csv`` file, named ``stem``."""
    try:
        text = data.decode("utf-8-sig")
    except UnicodeDecodeError as error:
        raise DemoFileError(f"the CSV file is not UTF-8 text: {error}") from error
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
            raise DemoFileError(f"line {reader.line_num}: {error}") from error
        number, cells = reader.line_num, [cell.strip() for cell in line]
        if not any(cells):
            continue  # a blank line
        if header is None:
            header = _csv_header(cells, number)
            continue
        if len(cells) != len(header):
            raise DemoFileError(f"line {number}: {len(cells)} columns, but the header has {len(header)}")
        values = [_csv_number(cell, number, column) for cell, column in zip(cells, header, strict=True)]
        times.append(values[0])
        rows.append(values[1:])
        if len(rows) > MAX_DEMO_STEPS:
            raise DemoFileError(f"line {number}: a demonstration has at most {MAX_DEMO_STEPS} samples")
    if header is None:
        raise DemoFileError("the CSV file is empty: it needs a header row ('t' or 'time', then the values)")
    if not rows:
        raise DemoFileError("the CSV file has a header but no rows of values")
    return stem, np.asarray(times), np.asarray(rows)


def from_npz(stem: str, data: bytes, filename: str = "upload.npz") -> Demo:
    """The one demonstration of an ``.npz`` file, named ``stem`` (its headers checked first)."""
    try:
        with zipfile.ZipFile(io.BytesIO(data)) as archive:
            members = {PurePath(name).stem: name for name in archive.namelist() if name.endswith(".npy")}
            for time_key, value_key in NPZ_KEYS:
                if time_key in members and value_key in members:
                    budget = [MAX_NPZ_BYTES]
                    times = _npy_member(archive, members[time_key], filename, budget)
                    values = _npy_member(archive, members[value_key], filename, budget)
                    return stem, times, values
    except DemoFileError:
        raise
    except (OSError, ValueError, EOFError, zipfile.BadZipFile, KeyError) as error:
        raise DemoFileError(f"cannot read {filename!r} as an .npz file: {error}") from error
    raise DemoFileError(
        f"{filename!r} needs arrays 'times' and 'values' (or 't' and 'y'), it has {sorted(members)}"
    )


def _npy_member(archive: zipfile.ZipFile, member: str, filename: str, budget: list[int]) -> np.ndarray:
    """The float array of ``member``; its header's byte count is charged to ``budget[0]`` first."""
    where = f"{filename!r}, member {member!r}"
    with archive.open(member) as stream:
        shape, fortran, dtype = _npy_header(stream, where)
        if dtype.hasobject or dtype.kind not in "iuf" or dtype.fields is not None:
            raise DemoFileError(f"{where} must hold real numbers, it holds {dtype}")
        nbytes = math.prod(shape) * dtype.itemsize
        if nbytes > budget[0]:
            raise DemoFileError(
                f"{where} declares shape {shape} of {dtype} = {nbytes} bytes; the arrays of an .npz "
                f"file may take at most {MAX_NPZ_BYTES} bytes"
            )
        budget[0] -= nbytes
        raw = stream.read(nbytes + 1)
    if len(raw) != nbytes:
        held = f"{len(raw)}" if len(raw) <= nbytes else "more than that"
        raise DemoFileError(
            f"{where} declares shape {shape} of {dtype} = {nbytes} bytes but holds {held} bytes "
            f"(limit {MAX_NPZ_BYTES} bytes)"
        )
    array = np.frombuffer(raw, dtype=dtype).reshape(shape, order="F" if fortran else "C")
    return np.asarray(array, dtype=float)


def _npy_header(stream: IO[bytes], where: str) -> tuple[tuple[int, ...], bool, np.dtype[np.generic]]:
    try:
        version = npy_format.read_magic(stream)
        if version == (1, 0):
            shape, fortran, dtype = npy_format.read_array_header_1_0(stream)
        elif version == (2, 0):
            shape, fortran, dtype = npy_format.read_array_header_2_0(stream)
        else:
            raise DemoFileError(f"{where} has .npy format version {version}; versions 1.0 and 2.0 are read")
    except DemoFileError:
        raise
    except (ValueError, OSError, EOFError) as error:
        raise DemoFileError(f"{where} has no valid .npy header: {error}") from error
    return tuple(int(n) for n in shape), bool(fortran), dtype


def _csv_header(cells: list[str], number: int) -> list[str]:
    if cells[0].lower() not in ("t", "time"):
        raise DemoFileError(
            f"line {number}: the header's first column must be 't' or 'time' (seconds), got {cells[0]!r}"
        )
    if len(cells) < 2:
        raise DemoFileError(f"line {number}: the header names no value column after {cells[0]!r}")
    return cells


def _csv_number(cell: str, line: int, column: str) -> float:
    try:
        value = float(cell)
    except ValueError:
        raise DemoFileError(f"line {line}, column {column!r}: {cell!r} is not a number") from None
    if not math.isfinite(value):
        raise DemoFileError(f"line {line}, column {column!r}: {cell!r} is not a finite number")
    return value


def _matrix(rows: Sequence[Sequence[float]]) -> np.ndarray:
    """(n, d) array of ``rows`` (ragged rows: ShapeError naming the row)."""
    widths = {len(row) for row in rows}
    if len(widths) > 1:
        first = len(rows[0])
        bad = next(i for i, row in enumerate(rows) if len(row) != first)
        raise ShapeError(f"values row {bad} has {len(rows[bad])} numbers, row 0 has {first}")
    return np.asarray(rows, dtype=float).reshape(len(rows), -1)


async def multipart_file(headers: Headers, body: bytes, limit: int) -> tuple[str, bytes]:
    """The file name and bytes of the part named ``file`` of a ``multipart/form-data`` ``body``.

    Raises:
        DemoFileError: A malformed body, or no part named ``file``.
    """

    async def chunks() -> AsyncGenerator[bytes, None]:
        yield body

    parser = MultiPartParser(headers, chunks(), max_files=1, max_fields=10, max_part_size=limit)
    try:
        form = await parser.parse()
    except MultiPartException as error:
        raise DemoFileError(f"malformed multipart body: {error.message}") from error
    try:
        part = form.get("file")
        if not isinstance(part, UploadFile):
            raise DemoFileError("the multipart body has no file part named 'file'")
        return part.filename or "", await part.read()
    finally:
        await form.close()
