"""A skill's generated motion as a file: CSV, NPZ or JSON, shared by REST and the 3D studio.

Every format holds the same arrays at n phases from 1 to 0 (one row per phase):

- ``phase`` (n,), ``time`` (n,) in [s];
- ``mean`` (n, d): the mean (poses x, y, z in [m], qw, qx, qy, qz for a taskspace skill);
- ``velocity`` (n, d'): the mean velocity per second (taskspace: linear [m/s] and world-frame
  angular [rad/s]);
- ``std`` (n, d'): the standard deviation (taskspace: position [m], orientation [rad]).

Formats:

- ``csv``: a header row ``phase,time,<mean columns>,<velocity columns>,<std columns>`` and one row
  per phase, every number written with 17 significant digits (read back exactly);
- ``npz``: the arrays above plus ``columns_mean``, ``columns_velocity``, ``columns_std`` and
  ``motion`` (text arrays, no pickle);
- ``json``: ``{"skill", "kind", "motion", "columns": {"mean", "velocity", "std"}, "phase",
  "time", "mean", "velocity", "std"}``.

``motion`` says what the ``mean`` arrays hold: "mean", or "sample <seed>" for one sampled motion
(its velocity then by finite differences, ``std`` still the skill's).
"""

from __future__ import annotations

import csv
import io
import re
from collections.abc import Iterator
from dataclasses import dataclass
from typing import TYPE_CHECKING, Literal, get_args

import msgspec
import numpy as np

if TYPE_CHECKING:  # the service imports this module: no import of it at run time
    from app.service.views import Trajectory

TrajectoryFormat = Literal["csv", "npz", "json"]
#: Formats a trajectory can be exported in.
TRAJECTORY_FORMATS: tuple[TrajectoryFormat, ...] = get_args(TrajectoryFormat)

_MEDIA_TYPES: dict[TrajectoryFormat, str] = {
    "csv": "text/csv",
    "npz": "application/octet-stream",
    "json": "application/json",
}
_POSE = ("x", "y", "z", "qw", "qx", "qy", "qz")
_ROWS_PER_PIECE = 4096  # rows encoded at a time: their Python floats are all a body holds at once
_TWIST = ("x", "y", "z", "rx", "ry", "rz")


@dataclass(frozen=True)
class TrajectoryFile:
    """An encoded trajectory: the file's name, its bytes and their media type."""

    filename: str
    content: bytes
    media_type: str


def columns(trajectory: Trajectory) -> tuple[tuple[str, ...], tuple[str, ...], tuple[str, ...]]:
    """Names of the mean's, the velocity's and the std's columns.

    Taskspace: ``x .. qz``, ``vx .. vrz``, ``sx .. srz``; else ``y0, y1, ...``, ``vy0, ...``,
    ``sy0, ...``.
    """
    if trajectory.kind == "taskspace":
        return _POSE, tuple(f"v{n}" for n in _TWIST), tuple(f"s{n}" for n in _TWIST)
    names = tuple(f"y{k}" for k in range(trajectory.mean.shape[1]))
    return names, tuple(f"v{n}" for n in names), tuple(f"s{n}" for n in names)


def file_stem(name: str) -> str:
    """A file name stem for a skill called ``name``: word characters, runs of others as "_"."""
    return re.sub(r"\W+", "_", name).strip("_") or "skill"


def motion_stem(skill_name: str, motion: str) -> str:
    """The file name stem of ``motion`` ("mean" or "sample <seed>") of skill ``skill_name``:
    the skill's stem for its mean, else with the motion appended (``reach_sample_3``)."""
    return file_stem(skill_name if motion == "mean" else f"{skill_name} {motion}")


def encode_trajectory(
    trajectory: Trajectory, skill_name: str, fmt: TrajectoryFormat, motion: str = "mean"
) -> TrajectoryFile:
    """``trajectory`` (generated with its velocity per second) as a ``fmt`` file.

    Args:
        motion: What ``trajectory.mean`` holds: "mean" or "sample <seed>" (names the file).

    Raises:
        ValueError: ``fmt`` is not one of :data:`TRAJECTORY_FORMATS`, or the trajectory has no
            velocity.
    """
    if fmt not in TRAJECTORY_FORMATS:
        raise ValueError(f"format must be one of {list(TRAJECTORY_FORMATS)}, got {fmt!r}")
    if trajectory.velocity is None:
        raise ValueError("generate the trajectory with its velocity (per second) to export it")
    names = columns(trajectory)
    arrays = {
        "phase": trajectory.phase,
        "time": trajectory.time,
        "mean": trajectory.mean,
        "velocity": trajectory.velocity,
        "std": trajectory.std,
    }
    if fmt == "csv":
        content = _csv(arrays, names)
    elif fmt == "npz":
        buffer = io.BytesIO()
        labels = {
            f"columns_{key}": np.array(n) for key, n in zip(("mean", "velocity", "std"), names, strict=True)
        }
        np.savez(buffer, **arrays, **labels, motion=np.array(motion))
        content = buffer.getvalue()
    else:
        body = {
            "skill": skill_name,
            "kind": trajectory.kind,
            "motion": motion,
            "columns": dict(zip(("mean", "velocity", "std"), names, strict=True)),
            **{key: value.tolist() for key, value in arrays.items()},
        }
        content = msgspec.json.encode(body)
    return TrajectoryFile(f"{motion_stem(skill_name, motion)}.{fmt}", content, _MEDIA_TYPES[fmt])


def _csv(arrays: dict[str, np.ndarray], names: tuple[tuple[str, ...], ...]) -> bytes:
    table = np.column_stack(
        [arrays["phase"], arrays["time"], arrays["mean"], arrays["velocity"], arrays["std"]]
    )
    text = io.StringIO()
    writer = csv.writer(text, lineterminator="\n")
    writer.writerow(["phase", "time", *names[0], *names[1], *names[2]])
    writer.writerows([f"{v:.17g}" for v in row] for row in table.tolist())
    return text.getvalue().encode()


def generated_json(trajectory: Trajectory) -> Iterator[bytes]:
    """The JSON body of a generated trajectory (``TrajectoryOut`` of the REST API), in pieces.

    Keys: phase, time, mean, std, samples, velocity (if generated), positions (the position part
    of the mean), for a taskspace skill poses (the whole mean), and departure (how far the
    via-points bend the skill from its demonstrations, :class:`~app.service.views.DepartureView`). Each piece encodes at most
    :data:`_ROWS_PER_PIECE` rows, so 100 samples of 10,000 steps never exist as Python floats
    all at once (they would take about 4 times the arrays' memory, and stay resident).
    """
    yield b'{"phase":' + msgspec.json.encode(trajectory.phase.tolist())
    yield b',"time":' + msgspec.json.encode(trajectory.time.tolist())
    yield b',"mean":'
    yield from _rows_json(trajectory.mean)
    yield b',"std":'
    yield from _rows_json(trajectory.std)
    yield b',"samples":['
    for index, sample in enumerate(trajectory.samples):
        if index:
            yield b","
        yield from _rows_json(sample)
    yield b"]"
    if trajectory.velocity is not None:
        yield b',"velocity":'
        yield from _rows_json(trajectory.velocity)
    yield b',"positions":'
    yield from _rows_json(trajectory.positions)
    if trajectory.kind == "taskspace":
        yield b',"poses":'
        yield from _rows_json(trajectory.mean)
    if trajectory.departure is not None:
        found = trajectory.departure
        yield b',"departure":' + msgspec.json.encode(
            {
                "peak_sigma": found.peak_sigma,
                "phase": found.phase,
                "outside_share": found.outside_share,
                "threshold": found.threshold,
                "ask_for_demonstration": found.ask_for_demonstration,
            }
        )
    yield b"}"


def _rows_json(array: np.ndarray) -> Iterator[bytes]:
    """A 2-D array as one JSON list of row lists, in pieces of :data:`_ROWS_PER_PIECE` rows."""
    yield b"["
    for start in range(0, len(array), _ROWS_PER_PIECE):
        piece = msgspec.json.encode(array[start : start + _ROWS_PER_PIECE].tolist())
        yield piece[1:-1] if start == 0 else b"," + piece[1:-1]
    yield b"]"
