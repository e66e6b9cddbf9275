"""The metadata of a LeRobot v3 dataset: ``meta/info.json``, the picked columns, episode records.

``meta/info.json`` gives the frame rate ``fps``, the ``data_path`` template of the frame files
(``data/chunk-{chunk_index:03d}/file-{file_index:03d}.parquet``) and each feature's ``dtype``,
``shape`` and ``names``. The records in ``meta/episodes/**/*.parquet`` say, per episode, which
frame file holds it (``data/chunk_index``, ``data/file_index``) and its ``length`` in frames
(a frame file holds whole episodes; its rows carry their ``episode_index``).
"""

from __future__ import annotations

import json
import math
from collections.abc import Iterable, Mapping
from dataclasses import dataclass
from typing import Any

import pyarrow as pa

from app.io.recordings.errors import RecordingError

#: Columns every frame has; they are the time base and the bookkeeping, not values to pick.
BOOKKEEPING = ("index", "episode_index", "frame_index", "timestamp", "task_index")
#: Feature dtypes whose values are numbers.
NUMERIC = ("float16", "float32", "float64", "int8", "int16", "int32", "int64", "uint8", "uint16", "uint32")
#: Columns an episode record needs.
EPISODE_COLUMNS = ("episode_index", "length", "data/chunk_index", "data/file_index")


@dataclass(frozen=True)
class Feature:
    """One feature of ``info.json``.

    Attributes:
        key: Its column name, e.g. ``observation.state``.
        dtype: ``float32``, ``int64``, ``video``, ...
        shape: Its shape per frame, e.g. (14,).
        names: One name per element, or None where ``info.json`` names none.
    """

    key: str
    dtype: str
    shape: tuple[int, ...]
    names: tuple[str, ...] | None

    @property
    def width(self) -> int:
        """Numbers per frame."""
        return math.prod(self.shape)


@dataclass(frozen=True)
class Info:
    """What ``meta/info.json`` says: frame rate [Hz], frame-file template and features by key."""

    fps: float
    data_path: str
    features: dict[str, Feature]

    def frame_file(self, chunk: int, file: int, where: str) -> str:
        """The path of the frame file ``(chunk, file)``, from the ``data_path`` template."""
        try:
            return self.data_path.format(chunk_index=chunk, file_index=file)
        except (KeyError, IndexError, ValueError, AttributeError) as error:
            raise RecordingError(
                f"{where}: 'data_path' {self.data_path!r} must name only {{chunk_index}} and {{file_index}}"
            ) from error

    def numeric(self) -> list[str]:
        """Keys of the features a user may pick (numbers, not bookkeeping)."""
        return [k for k, f in self.features.items() if f.dtype in NUMERIC and k not in BOOKKEEPING]


@dataclass(frozen=True)
class Selection:
    """Some elements of a feature: ``key`` and the (k,) element indices, in the order picked."""

    key: str
    elements: tuple[int, ...]
    width: int


@dataclass(frozen=True)
class EpisodeRecord:
    """Where an episode's frames are: its ``length`` frames lie in the frame file ``(chunk, file)``."""

    index: int
    length: int
    chunk: int
    file: int


def read_info(text: str, where: str) -> Info:
    """The metadata of the ``info.json`` text (``where`` names it in messages).

    Raises:
        RecordingError: Not JSON, not format v3, or a field missing or malformed.
    """
    try:
        doc = json.loads(text)
    except json.JSONDecodeError as error:
        raise RecordingError(f"{where} is not JSON: {error}") from error
    if not isinstance(doc, dict):
        raise RecordingError(f"{where} must hold a JSON object")
    version = str(doc.get("codebase_version", ""))
    if not version.startswith("v3"):
        raise RecordingError(
            f"{where} has codebase_version {version or None!r}; LeRobot datasets v3.x are read"
        )
    fps, data_path, features = doc.get("fps"), doc.get("data_path"), doc.get("features")
    if isinstance(fps, bool) or not isinstance(fps, int | float) or not (math.isfinite(fps) and fps > 0):
        raise RecordingError(f"{where}: 'fps' must be a number of frames per second > 0, got {fps!r}")
    if not isinstance(data_path, str) or "{chunk_index" not in data_path or "{file_index" not in data_path:
        raise RecordingError(
            f"{where}: 'data_path' must be a template with {{chunk_index}} and {{file_index}}, got {data_path!r}"
        )
    if not isinstance(features, dict):
        raise RecordingError(f"{where}: 'features' must be an object of features by column name")
    return Info(float(fps), data_path, {key: _feature(key, spec, where) for key, spec in features.items()})


def _feature(key: str, spec: Any, where: str) -> Feature:
    if not isinstance(spec, dict) or not isinstance(spec.get("dtype"), str):
        raise RecordingError(f"{where}: feature {key!r} needs a 'dtype'")
    shape = spec.get("shape", [1])
    if not (isinstance(shape, list) and all(isinstance(n, int) and n >= 1 for n in shape)):
        raise RecordingError(f"{where}: feature {key!r} has shape {shape!r}; a list of sizes >= 1 is needed")
    names = spec.get("names")
    if isinstance(names, Mapping) and len(names) == 1:  # older datasets: {"motors": [...]}
        names = next(iter(names.values()))
    if not (
        isinstance(names, list) and len(names) == math.prod(shape) and all(isinstance(n, str) for n in names)
    ):
        names = None  # none, or not one per element (e.g. ["dim"])
    return Feature(key, spec["dtype"], tuple(shape), None if names is None else tuple(names))


def select(spec: str, info: Info, where: str) -> Selection:
    """The feature and elements of ``spec``: ``key``, ``key[0:3]``, ``key[0,2]`` or ``key[x,y]``.

    Raises:
        RecordingError: An unknown or non-numeric column (the message lists the numeric ones), an
            index out of range, or a name the feature lacks (the message lists its names).
    """
    key, bracket, inside = spec.partition("[")
    key = key.strip()
    if key not in info.numeric():
        kind = "has no column" if key not in info.features else "has no numeric column"
        raise RecordingError(
            f"{where} {kind} {key!r}; its numeric columns: {', '.join(info.numeric()) or 'none'}"
        )
    feature = info.features[key]
    if not bracket:
        return Selection(key, tuple(range(feature.width)), feature.width)
    if not inside.endswith("]"):
        raise RecordingError(
            f"column {spec!r}: elements are picked as {key}[0:3], {key}[0,2] or {key}[name,...]"
        )
    elements: list[int] = []
    for item in (part.strip() for part in inside[:-1].split(",")):
        elements.extend(_elements(item, feature, spec))
    if not elements:
        raise RecordingError(f"column {spec!r} picks no element")
    return Selection(key, tuple(elements), feature.width)


def _elements(item: str, feature: Feature, spec: str) -> list[int]:
    """Element indices of one item of a column's brackets: an index, a slice ``a:b`` or a name."""
    width = feature.width
    if feature.names is not None and item in feature.names:
        return [feature.names.index(item)]
    try:
        if ":" in item:
            low, _, high = item.partition(":")
            indices = list(range(width))[slice(int(low) if low else None, int(high) if high else None)]
        else:
            indices = [int(item)]
    except ValueError:
        named = f"its names: {', '.join(feature.names)}" if feature.names else "info.json names none"
        raise RecordingError(
            f"column {spec!r}: {item!r} is neither an index nor an element's name ({named})"
        ) from None
    if any(not 0 <= i < width for i in indices):
        raise RecordingError(
            f"column {spec!r}: index {item} is out of range; {feature.key!r} has elements 0 to {width - 1}"
        )
    return indices


def episode_records(tables: Iterable[tuple[str, pa.Table]]) -> dict[int, EpisodeRecord]:
    """The episode records of ``(path, table)`` pairs of ``meta/episodes``, by episode index.

    Args:
        tables: Each file's path and its :data:`EPISODE_COLUMNS`.

    Raises:
        RecordingError: An empty field, or an episode listed twice.
    """
    records: dict[int, EpisodeRecord] = {}
    for path, table in tables:
        for row in table.select(list(EPISODE_COLUMNS)).to_pylist():
            if None in row.values():
                raise RecordingError(f"{path}: the episode record {row} has an empty field")
            record = EpisodeRecord(*(int(row[c]) for c in EPISODE_COLUMNS))
            if record.index in records:
                raise RecordingError(f"{path}: episode {record.index} is listed twice in meta/episodes")
            records[record.index] = record
    return records


def ranges(indices: Iterable[int]) -> str:
    """``0-4, 7, 9-12`` for the sorted indices (an empty list: ``none``)."""
    spans: list[list[int]] = []
    for i in sorted(indices):
        if spans and i == spans[-1][1] + 1:
            spans[-1][1] = i
        else:
            spans.append([i, i])
    return ", ".join(f"{a}" if a == b else f"{a}-{b}" for a, b in spans) or "none"
