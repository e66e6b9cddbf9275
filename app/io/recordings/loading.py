"""Any file or directory a user hands over, to demonstrations: the one dispatch of CLI and REST.

- a directory with ``meta/info.json``, or a ``.zip`` of one: a LeRobot v3 dataset;
- an ``.mcap`` file, or a directory with ``metadata.yaml`` (rosbag2): a ROS 2 recording;
- anything else: a demonstration file of :mod:`app.io.demos` (``.json``, ``.csv``, ``.npz``).

The readers of each kind are imported when first needed: they need the ``formats`` extra
(pyarrow, mcap, rosbags) and, for forward kinematics, MuJoCo.
"""

from __future__ import annotations

from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path, PurePath
from typing import TYPE_CHECKING

from app.io.demos import FORMATS, Demo, decode
from app.io.recordings.errors import RecordingError
from app.io.recordings.options import RecordingOptions

if TYPE_CHECKING:
    from app.io.recordings.ros_source import RosRecording
    from app.io.recordings.tree import DatasetTree
    from app.sim.scene import Scene

#: File types of recordings that can be uploaded: a ROS 2 MCAP file, a zipped LeRobot dataset.
RECORDING_FORMATS = (".mcap", ".zip")
#: Every file type an upload may have.
UPLOAD_FORMATS = (*FORMATS, *RECORDING_FORMATS)


@contextmanager
def _needs(what: str) -> Iterator[None]:
    """Turns a missing package of the readers' imports into a RecordingError saying what to install."""
    try:
        yield
    except ModuleNotFoundError as error:
        raise RecordingError(
            f"reading {what} needs the package {error.name!r}: pip install 'vmp-studio[formats]'"
        ) from error


def is_recording(path: Path) -> bool:
    """Whether ``path`` is a recording rather than a demonstration file."""
    if path.is_dir():
        return True
    return path.suffix.lower() in RECORDING_FORMATS


def load_file(path: Path, options: RecordingOptions) -> list[Demo]:
    """The demonstrations of the file or directory ``path`` (kinds in the module docstring).

    Raises:
        RecordingError: Not a recording or demonstration file, options that do not apply to
            it, or a recording that cannot become demonstrations.
        pydantic.ValidationError: A JSON file that does not match the format.
    """
    if not is_recording(path):
        _no_options(path.name, options)
        return decode(path.name, path.read_bytes())
    if path.is_dir() and (path / "meta" / "info.json").is_file():
        with _needs("a LeRobot dataset"):
            from app.io.recordings.tree import DirectoryTree
        return _lerobot(DirectoryTree(path), options)
    if path.is_dir() and (path / "metadata.yaml").is_file():
        with _needs("a rosbag2 directory"):
            from app.io.recordings.rosbag2_dir import Rosbag2Recording
        return _ros(Rosbag2Recording(path), options)
    if path.is_dir():
        raise RecordingError(
            f"{str(path)!r} is neither a LeRobot dataset (meta/info.json) nor a rosbag2 directory (metadata.yaml)"
        )
    if path.suffix.lower() == ".mcap":  # read where it lies: a recording may be larger than memory
        with _needs("an MCAP file"):
            from app.io.recordings.mcap_file import McapRecording
        return _ros(McapRecording(path), options)
    return decode_recording(path.name, path.read_bytes(), options)


def decode_upload(
    filename: str, data: bytes, options: RecordingOptions, max_archive_bytes: int | None = None
) -> list[Demo]:
    """The demonstrations of an uploaded file named ``filename`` (its suffix says the kind).

    Args:
        filename: The file's name (a suffix of :data:`UPLOAD_FORMATS`).
        data: Its bytes.
        options: What to pick in a recording; default for a demonstration file.
        max_archive_bytes: Most bytes a zipped dataset's files may declare, inflated (None:
            :data:`~app.io.recordings.archive.MAX_ARCHIVE_BYTES`).
    """
    if PurePath(filename).suffix.lower() not in RECORDING_FORMATS:
        _no_options(filename, options)
        return decode(filename, data)
    return decode_recording(filename, data, options, max_archive_bytes)


def decode_recording(
    filename: str, data: bytes, options: RecordingOptions, max_archive_bytes: int | None = None
) -> list[Demo]:
    """The demonstrations of the bytes of an ``.mcap`` file or a ``.zip`` of a LeRobot dataset."""
    suffix = PurePath(filename).suffix.lower()
    if suffix == ".mcap":
        with _needs("an MCAP file"):
            from app.io.recordings.mcap_file import McapRecording
        return _ros(McapRecording(data, filename), options)
    if suffix == ".zip":
        with _needs("a zipped LeRobot dataset"):
            from app.io.recordings.archive import MAX_ARCHIVE_BYTES, ZipTree
        return _lerobot(
            ZipTree(data, filename, MAX_ARCHIVE_BYTES if max_archive_bytes is None else max_archive_bytes),
            options,
        )
    raise RecordingError(
        f"unknown recording type {suffix or filename!r}; use one of {list(RECORDING_FORMATS)}"
    )


def _lerobot(tree: DatasetTree, options: RecordingOptions) -> list[Demo]:
    from app.io.recordings.lerobot import load_lerobot

    time_base = options.for_kind("lerobot")
    demos = load_lerobot(tree, options.columns, options.episodes, time_base)
    return _joint_choice(demos, options)


def _ros(recording: RosRecording, options: RecordingOptions) -> list[Demo]:
    from app.io.recordings.ros import choose_topic, load_ros
    from app.io.recordings.ros_messages import JOINT_STATE

    with recording:
        time_base = options.for_kind("ros")
        topic, kind = choose_topic(recording, options.topic)
        arm, joints = _arm(options.forward_kinematics or options.joint_space), options.joints
        if arm is not None:
            if kind != JOINT_STATE:
                use = (
                    "forward kinematics maps joint positions to poses"
                    if options.forward_kinematics
                    else "a joint-space skill takes joint positions"
                )
                raise RecordingError(f"{use}; topic {topic!r} carries {kind}")
            joints = joints or arm[0].config.arms[arm[1]].joints  # the arm's joints, by name
        demos = load_ros(recording, topic, options.segments, time_base, joints)
    return _joint_choice(demos, options)


def _joint_choice(demos: list[Demo], options: RecordingOptions) -> list[Demo]:
    """``demos`` of joint positions as the arm's hand poses (forward kinematics), or as joint
    angles checked against the arm's limits (joint space); else as they are."""
    arm = _arm(options.forward_kinematics or options.joint_space)
    if arm is None:
        return demos
    with _needs("forward kinematics"):
        from app.io.recordings.kinematics import checked_joint_angles, to_task_space
    if options.forward_kinematics is not None:
        return to_task_space(demos, *arm)
    return checked_joint_angles(demos, *arm)


def _arm(choice: tuple[str, str] | None) -> tuple[Scene, str] | None:
    """The loaded scene and the arm's name, if forward kinematics is asked for.

    Raises:
        SceneError: An unknown scene or arm (the message lists the ones there are).
    """
    if choice is None:
        return None
    with _needs("forward kinematics"):
        from app.sim.scene import Scene

    scene = Scene.load(choice[0])
    scene.arm(choice[1])
    return scene, choice[1]


def _no_options(filename: str, options: RecordingOptions) -> None:
    if not options.is_default:
        raise RecordingError(
            f"{filename!r} is a demonstration file ({', '.join(FORMATS)}); recording options apply to "
            f"LeRobot datasets, .mcap files and rosbag2 directories"
        )
