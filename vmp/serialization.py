"""Saving models without pickle: plain dicts of lists, and ``.npz`` files.

``write_npz`` stores every numeric list of a model's dict as a native array and the remaining
structure as a JSON string, so ``read_npz`` returns a dict equal to the one written, bit for
bit (floats are IEEE doubles in both forms). Files are read with ``allow_pickle=False``.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np

from vmp.exceptions import SerializationError

_ARRAY_KEY = "__array__"
_STRUCTURE_KEY = "__structure__"


def check_format(data: dict[str, Any], name: str, version: int) -> None:
    """Raise SerializationError unless ``data`` says it is ``name`` at ``version``."""
    if not isinstance(data, dict):
        raise SerializationError(f"expected a dict describing a {name}, got {type(data).__name__}")
    if data.get("format") != name:
        raise SerializationError(f"expected format {name!r}, got {data.get('format')!r}")
    if data.get("version") != version:
        raise SerializationError(
            f"{name} version {data.get('version')!r} is not supported (expected {version})"
        )


def _numeric_array(value: Any) -> np.ndarray | None:
    if not isinstance(value, list) or not value:
        return None
    try:
        array = np.asarray(value)
    except ValueError:
        return None
    if array.dtype.kind not in "fi" or array.dtype == object:
        return None
    return array


def write_npz(path: str | Path, data: dict[str, Any]) -> None:
    """Write a model dict (lists, numbers, strings, None, nested dicts) to ``path`` (.npz)."""
    arrays: dict[str, np.ndarray] = {}

    def pack(value: Any) -> Any:
        array = _numeric_array(value)
        if array is not None:
            key = f"a{len(arrays)}"
            arrays[key] = array
            return {_ARRAY_KEY: key}
        if isinstance(value, dict):
            return {k: pack(v) for k, v in value.items()}
        if isinstance(value, list):
            return [pack(v) for v in value]
        return value

    structure = json.dumps(pack(data))
    payload: dict[str, Any] = {**arrays, _STRUCTURE_KEY: np.array(structure)}
    np.savez(path, **payload)


def read_npz(path: str | Path) -> dict[str, Any]:
    """Read a dict written by :func:`write_npz`."""
    try:
        with np.load(path, allow_pickle=False) as archive:
            arrays = {key: archive[key] for key in archive.files}
    except (OSError, ValueError) as error:
        raise SerializationError(f"cannot read {path}: {error}") from error
    if _STRUCTURE_KEY not in arrays:
        raise SerializationError(f"{path} was not written by vmp (no {_STRUCTURE_KEY} entry)")

    def unpack(value: Any) -> Any:
        if isinstance(value, dict):
            if set(value) == {_ARRAY_KEY}:
                return arrays[value[_ARRAY_KEY]].tolist()
            return {k: unpack(v) for k, v in value.items()}
        if isinstance(value, list):
            return [unpack(v) for v in value]
        return value

    result: dict[str, Any] = unpack(json.loads(str(arrays[_STRUCTURE_KEY])))
    return result
