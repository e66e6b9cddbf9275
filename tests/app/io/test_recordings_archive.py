"""A LeRobot dataset zipped: read in memory like the directory; unsafe or oversized archives refused
before anything is inflated."""

from __future__ import annotations

import io
import zipfile
from pathlib import Path

import numpy as np
import pytest

from app.io.recordings import RecordingError, RecordingOptions, decode_recording, load_file
from app.io.recordings.archive import ZipTree
from tests.app.io.writers import lerobot_episodes, write_lerobot


def zipped(root: Path, prefix: str = "", extra: dict[str, bytes] | None = None) -> bytes:
    """The bytes of a zip of the directory ``root``, its members under ``prefix``."""
    buffer = io.BytesIO()
    with zipfile.ZipFile(buffer, "w", zipfile.ZIP_DEFLATED) as archive:
        for path in sorted(root.rglob("*")):
            if path.is_file():
                archive.write(path, prefix + path.relative_to(root).as_posix())
        for name, data in (extra or {}).items():
            archive.writestr(name, data)
    return buffer.getvalue()


@pytest.fixture
def dataset(tmp_path: Path) -> Path:
    return write_lerobot(tmp_path / "pick_cube", lerobot_episodes([8, 6, 9]), files=2)


@pytest.mark.parametrize("prefix", ["", "pick_cube/"])
def test_a_zipped_dataset_reads_as_its_directory(dataset: Path, prefix: str) -> None:
    options = RecordingOptions.parse(columns=["observation.state[x,y,z]"], episodes="2,0")
    data = zipped(
        dataset, prefix, {prefix + "videos/observation.images.top/chunk-000/file-000.mp4": b"\0" * 4096}
    )
    from_zip = decode_recording("pick_cube.zip", data, options)
    from_directory = load_file(dataset, options)
    assert [name for name, _, _ in from_zip] == ["episode_0002", "episode_0000"]
    for (_, t, y), (_, t_dir, y_dir) in zip(from_zip, from_directory, strict=True):
        np.testing.assert_array_equal(t, t_dir)
        np.testing.assert_array_equal(y, y_dir)


@pytest.mark.parametrize("name", ["../x", "pick_cube/../../x", "/etc/x", "C:/x", "data\\..\\x"])
def test_members_outside_the_archive_are_refused(dataset: Path, name: str) -> None:
    data = zipped(dataset, extra={name: b"x"})
    with pytest.raises(
        RecordingError, match=r"has the member .*; members must be relative paths inside the archive"
    ):
        decode_recording("evil.zip", data, RecordingOptions())


def test_the_declared_sizes_are_checked_before_inflating(dataset: Path) -> None:
    data = zipped(dataset)
    with zipfile.ZipFile(io.BytesIO(data)) as archive:
        declared = sum(i.file_size for i in archive.infolist() if i.filename.startswith(("meta/", "data/")))
    with pytest.raises(
        RecordingError,
        match=rf"declares {declared} bytes for its meta/ and data/ files once inflated; a dataset archive may hold at most {declared - 1} bytes",
    ):
        ZipTree(data, "big.zip", max_bytes=declared - 1)
    assert ZipTree(data, "big.zip", max_bytes=declared).files("meta/episodes")
    videos = zipped(dataset, extra={"videos/top/file-000.mp4": b"\0" * (declared + 1)})  # never inflated
    assert len(decode_recording("videos.zip", videos, RecordingOptions(), max_archive_bytes=declared)) == 3


def test_a_zip_without_a_dataset_or_not_a_zip_is_refused(dataset: Path) -> None:
    with pytest.raises(
        RecordingError, match=r"'notes.zip' holds no meta/info.json; zip a LeRobot dataset's directory"
    ):
        decode_recording("notes.zip", zipped(dataset / "data"), RecordingOptions())
    with pytest.raises(RecordingError, match=r"cannot read 'junk.zip' as a zip archive"):
        decode_recording("junk.zip", b"PK not really", RecordingOptions())
