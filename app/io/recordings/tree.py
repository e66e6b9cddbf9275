"""The files of a dataset, by relative POSIX path: a directory on disk or a checked zip archive."""

from __future__ import annotations

from abc import ABC, abstractmethod
from pathlib import Path, PurePosixPath

import pyarrow as pa
import pyarrow.parquet as pq

from app.io.recordings.errors import RecordingError


class DatasetTree(ABC):
    """Read access to a dataset's files; ``name`` says which dataset in messages."""

    name: str

    @abstractmethod
    def files(self, under: str) -> list[str]:
        """Sorted relative paths of the files below the folder ``under`` (e.g. ``meta/episodes``)."""

    @abstractmethod
    def read(self, path: str) -> bytes | Path:
        """The bytes of the file ``path``, or its path on disk (read by pyarrow itself).

        Raises:
            RecordingError: No such file.
        """

    def text(self, path: str) -> str:
        """The UTF-8 text of the file ``path``."""
        data = self.read(path)
        try:
            return data.read_text(encoding="utf-8") if isinstance(data, Path) else data.decode("utf-8")
        except (OSError, UnicodeDecodeError) as error:
            raise RecordingError(f"cannot read {path!r} of {self.name!r} as UTF-8 text: {error}") from error

    def table(self, path: str, columns: list[str]) -> pa.Table:
        """The ``columns`` of the parquet file ``path``.

        Raises:
            RecordingError: Not a parquet file, or a column missing (the message lists its columns).
        """
        data = self.read(path)
        try:
            file = pq.ParquetFile(str(data) if isinstance(data, Path) else pa.BufferReader(data))
            missing = [c for c in columns if c not in file.schema_arrow.names]
            if missing:
                raise RecordingError(
                    f"{path!r} of {self.name!r} has no column {missing[0]!r}; "
                    f"its columns: {', '.join(file.schema_arrow.names)}"
                )
            return file.read(columns=columns)
        except (OSError, pa.ArrowException) as error:
            raise RecordingError(
                f"cannot read {path!r} of {self.name!r} as a parquet file: {error}"
            ) from error


class DirectoryTree(DatasetTree):
    """A dataset in a directory on disk."""

    def __init__(self, root: Path) -> None:
        self.root, self.name = root, str(root)

    def files(self, under: str) -> list[str]:
        folder = self.root / under
        return sorted(p.relative_to(self.root).as_posix() for p in folder.rglob("*") if p.is_file())

    def read(self, path: str) -> Path:
        relative = PurePosixPath(path)
        if relative.is_absolute() or ".." in relative.parts:
            raise RecordingError(f"{self.name!r}: {path!r} lies outside the dataset")
        file = self.root / relative
        if not file.is_file():
            raise RecordingError(f"{self.name!r} has no file {path!r}")
        return file
