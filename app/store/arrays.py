"""Byte encodings of what the store keeps in BLOB columns: arrays as ``.npy``, directories as zip.

Both formats are read without pickle, so a stored value can never execute code when loaded.
"""

from __future__ import annotations

import io
import zipfile
import zlib
from pathlib import Path, PurePosixPath

import numpy as np
import numpy.typing as npt

from app.store.errors import StoreError

_NUMERIC_KINDS = "biufc"  # bool, signed and unsigned integer, float, complex
_ZIP_DATE_TIME = (1980, 1, 1, 0, 0, 0)  # the earliest zip date: packed bytes do not depend on mtimes


def to_npy(array: npt.ArrayLike) -> bytes:
    """Encodes a numeric array in the ``.npy`` format.

    Args:
        array: Any array-like of numbers (typically float64 times or values).

    Returns:
        The ``.npy`` bytes, dtype and shape included; :func:`from_npy` restores them bit for bit.

    Raises:
        StoreError: If ``array`` is ragged or its dtype is not numeric (e.g. object or string).
    """
    try:
        values = np.asarray(array)
    except ValueError as exc:
        raise StoreError(f"cannot store {type(array).__name__} as an array: {exc}") from exc
    if values.dtype.kind not in _NUMERIC_KINDS:
        raise StoreError(f"cannot store an array of dtype {values.dtype}: only numeric arrays are stored")
    buffer = io.BytesIO()
    np.save(buffer, values, allow_pickle=False)
    return buffer.getvalue()


def from_npy(data: bytes) -> np.ndarray:
    """Decodes bytes written by :func:`to_npy`.

    Args:
        data: The ``.npy`` bytes.

    Returns:
        A new writable array with the stored dtype and shape.

    Raises:
        StoreError: If ``data`` is truncated, not ``.npy`` or holds pickled (object) data.
    """
    try:
        values = np.load(io.BytesIO(data), allow_pickle=False)
    except (ValueError, EOFError, OSError) as exc:
        raise StoreError(f"stored array is corrupt or not a plain .npy array: {exc}") from exc
    if not isinstance(values, np.ndarray):  # an .npz archive loads as a lazy NpzFile
        raise StoreError("stored array is an .npz archive, not a single .npy array")
    return values


def pack_directory(directory: Path) -> bytes:
    """Packs every file under a directory into a deflated zip archive.

    Members are named by their POSIX path relative to ``directory``, sorted and dated 1980-01-01,
    so the same files always give the same bytes. Empty directories are not kept.

    Args:
        directory: The directory to pack (e.g. one written by ``Generalizer.save``).

    Returns:
        The zip bytes.

    Raises:
        StoreError: If ``directory`` is not a directory.
    """
    directory = Path(directory)
    if not directory.is_dir():
        raise StoreError(f"cannot pack {directory}: not a directory")
    files = {path.relative_to(directory).as_posix(): path for path in directory.rglob("*") if path.is_file()}
    buffer = io.BytesIO()
    with zipfile.ZipFile(buffer, "w") as archive:
        for name in sorted(files):
            info = zipfile.ZipInfo(name, date_time=_ZIP_DATE_TIME)
            info.compress_type = zipfile.ZIP_DEFLATED
            info.create_system = 3  # Unix, whatever the platform packing
            info.external_attr = 0o644 << 16
            archive.writestr(info, files[name].read_bytes())
    return buffer.getvalue()


def unpack_directory(data: bytes, directory: Path) -> None:
    """Extracts an archive written by :func:`pack_directory` into a directory.

    Every member name is checked before anything is written: absolute names, drive letters,
    backslashes and ``..`` components are refused, so no file can land outside ``directory``.
    Existing files of the same name are overwritten.

    Args:
        data: The zip bytes.
        directory: The target directory; created with its parents if missing.

    Raises:
        StoreError: If ``data`` is not a valid zip archive or a member name is unsafe.
    """
    directory = Path(directory)
    try:
        with zipfile.ZipFile(io.BytesIO(data)) as archive:
            members = archive.infolist()
            for info in members:
                _check_member_name(info.filename)
            directory.mkdir(parents=True, exist_ok=True)
            for info in members:
                target = directory.joinpath(*PurePosixPath(info.filename).parts)
                if info.is_dir():
                    target.mkdir(parents=True, exist_ok=True)
                    continue
                target.parent.mkdir(parents=True, exist_ok=True)
                target.write_bytes(archive.read(info))
    except (zipfile.BadZipFile, zlib.error, EOFError) as exc:
        raise StoreError(f"stored directory is not a valid zip archive: {exc}") from exc


def _check_member_name(name: str) -> None:
    """Raises :class:`StoreError` unless ``name`` is a safe relative POSIX path."""
    path = PurePosixPath(name)
    unsafe = (
        not name
        or "\\" in name
        or path.is_absolute()
        or ".." in path.parts
        or (path.parts and ":" in path.parts[0])  # a Windows drive such as "C:"
    )
    if unsafe:
        raise StoreError(f"stored directory has an unsafe member name {name!r}")
