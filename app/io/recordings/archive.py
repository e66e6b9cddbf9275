"""A LeRobot dataset uploaded as a ``.zip`` of its directory, read in memory after checks.

Before anything is inflated, every member's name is checked (no absolute path, no ``..``) and
the sizes the archive declares for the files read (``meta/`` and ``data/``; videos are never
inflated) are summed against a limit. The dataset's root is the archive's top or its one folder
that holds ``meta/info.json``. A member must inflate to exactly the size it declares.
"""

from __future__ import annotations

import io
import zipfile
from pathlib import PurePosixPath

from app.io.recordings.errors import RecordingError
from app.io.recordings.tree import DatasetTree

#: Most bytes the ``meta/`` and ``data/`` files of a dataset archive may declare, inflated.
MAX_ARCHIVE_BYTES = 256 * 1024 * 1024
#: Most members an archive may list.
MAX_MEMBERS = 100_000
#: The folders of a dataset that are read.
READ_FOLDERS = ("meta", "data")


def check_member_name(name: str, archive: str) -> None:
    """Raises RecordingError if the member ``name`` is absolute or climbs out with ``..``."""
    parts = PurePosixPath(name.replace("\\", "/")).parts
    if name.startswith(("/", "\\")) or (parts and parts[0].endswith(":")) or ".." in parts:
        raise RecordingError(
            f"{archive!r} has the member {name!r}; members must be relative paths inside the archive "
            "(no leading '/', drive or '..')"
        )


class ZipTree(DatasetTree):
    """The dataset in the bytes of a zip archive.

    Args:
        data: The archive's bytes.
        name: Its file name, for messages.
        max_bytes: Most bytes its ``meta/`` and ``data/`` files may declare, inflated.

    Raises:
        RecordingError: Not a zip archive, a member named outside it, no ``meta/info.json``, or
            declared sizes over ``max_bytes``.
    """

    def __init__(self, data: bytes, name: str, max_bytes: int = MAX_ARCHIVE_BYTES) -> None:
        self.name, self.max_bytes = name, max_bytes
        try:
            self._archive = zipfile.ZipFile(io.BytesIO(data))
        except (zipfile.BadZipFile, OSError, ValueError) as error:
            raise RecordingError(f"cannot read {name!r} as a zip archive: {error}") from error
        infos = self._archive.infolist()
        if len(infos) > MAX_MEMBERS:
            raise RecordingError(
                f"{name!r} lists {len(infos)} members; an archive may list at most {MAX_MEMBERS}"
            )
        for info in infos:
            check_member_name(info.filename, name)
        root = _root([info.filename for info in infos], name)
        self._members = {
            info.filename[len(root) :]: info
            for info in infos
            if not info.is_dir()
            and info.filename.startswith(root)
            and info.filename[len(root) :].split("/", 1)[0] in READ_FOLDERS
        }
        declared = sum(info.file_size for info in self._members.values())
        if declared > max_bytes:
            raise RecordingError(
                f"{name!r} declares {declared} bytes for its meta/ and data/ files once inflated; "
                f"a dataset archive may hold at most {max_bytes} bytes there"
            )

    def files(self, under: str) -> list[str]:
        prefix = under.rstrip("/") + "/"
        return sorted(path for path in self._members if path.startswith(prefix))

    def read(self, path: str) -> bytes:
        info = self._members.get(path)
        if info is None:
            raise RecordingError(f"{self.name!r} has no file {path!r}")
        try:
            with self._archive.open(info) as stream:
                raw = stream.read(info.file_size + 1)
        except (zipfile.BadZipFile, OSError, ValueError, EOFError) as error:
            raise RecordingError(f"cannot inflate {path!r} of {self.name!r}: {error}") from error
        if len(raw) != info.file_size:
            held = f"{len(raw)} bytes" if len(raw) < info.file_size else "more"
            raise RecordingError(
                f"{path!r} of {self.name!r} declares {info.file_size} bytes but inflates to {held}"
            )
        return raw


def _root(names: list[str], archive: str) -> str:
    """The prefix (``""`` or ``"folder/"``) under which ``meta/info.json`` lies."""
    for name in sorted(names, key=len):
        if name == "meta/info.json" or (name.endswith("/meta/info.json") and name.count("/") == 2):
            return name[: -len("meta/info.json")]
    raise RecordingError(
        f"{archive!r} holds no meta/info.json; zip a LeRobot dataset's directory "
        "(meta/info.json, meta/episodes/, data/) at the archive's top or in one folder"
    )
