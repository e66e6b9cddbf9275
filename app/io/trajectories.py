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
- ``npz``: the arrays above plus ``columns_mean``, ``columns_velocity``, ``columns_std`` (text
  arrays, no pickle);
- ``json``: ``{"skill", "kind", "columns": {"mean", "velocity", "std"}, "phase", "time",
  "mean", "velocity", "std"}``.
"""

from __future__ import annotations

import csv
import io
import re
from dataclasses import dataclass
from typing import Literal, get_args

import msgspec
import numpy as np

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


def encode_trajectory(trajectory: Trajectory, skill_name: str, fmt: TrajectoryFormat) -> TrajectoryFile:
    """``trajectory`` (generated with its velocity per second) as a ``fmt`` file.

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
        np.savez(buffer, **arrays, **labels)
        content = buffer.getvalue()
    else:
        body = {
            "skill": skill_name,
            "kind": trajectory.kind,
            "columns": dict(zip(("mean", "velocity", "std"), names, strict=True)),
            **{key: value.tolist() for key, value in arrays.items()},
        }
        content = msgspec.json.encode(body)
    return TrajectoryFile(f"{file_stem(skill_name)}.{fmt}", content, _MEDIA_TYPES[fmt])


def _csv(arrays: dict[str, np.ndarray], names: tuple[tuple[str, ...], ...]) -> bytes:
    table = np.column_stack(
        [arrays["phase"], arrays["time"], arrays["mean"], arrays["velocity"], arrays["std"]]
    )
    text = io.StringIO()
    writer = csv.writer(text, lineterminator="\n")
    writer.writerow(["phase", "time", *names[0], *names[1], *names[2]])
    writer.writerows([f"{v:.17g}" for v in row] for row in table.tolist())
    return text.getvalue().encode()
