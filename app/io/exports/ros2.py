"""ROS 2 messages as MCAP's ``ros2msg`` schemas take them: definition texts and message dicts.

A schema's text is the message's own fields followed, for every type it uses (depth first,
each once), by a line of 80 "=", a line ``MSG: <package>/<Type>`` and that type's fields: the
concatenated form ROS 2's rosbag2 writes and Foxglove, ``ros2 bag`` and ``mcap_ros2`` read.
Field lists are those of ROS 2 (Humble and later) without comments or default values.

Quaternions: the studio's poses are ``[x, y, z, qw, qx, qy, qz]`` (w first, as MuJoCo and
:mod:`vmp.quaternion`); ``geometry_msgs/Quaternion`` orders them x, y, z, w.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import numpy.typing as npt

#: Fields of each message type used here, by its short name ``<package>/<Type>``.
FIELDS: dict[str, tuple[str, ...]] = {
    "builtin_interfaces/Time": ("int32 sec", "uint32 nanosec"),
    "builtin_interfaces/Duration": ("int32 sec", "uint32 nanosec"),
    "std_msgs/Header": ("builtin_interfaces/Time stamp", "string frame_id"),
    "geometry_msgs/Point": ("float64 x", "float64 y", "float64 z"),
    "geometry_msgs/Quaternion": ("float64 x", "float64 y", "float64 z", "float64 w"),
    "geometry_msgs/Vector3": ("float64 x", "float64 y", "float64 z"),
    "geometry_msgs/Pose": ("geometry_msgs/Point position", "geometry_msgs/Quaternion orientation"),
    "geometry_msgs/PoseStamped": ("std_msgs/Header header", "geometry_msgs/Pose pose"),
    "geometry_msgs/Wrench": ("geometry_msgs/Vector3 force", "geometry_msgs/Vector3 torque"),
    "geometry_msgs/WrenchStamped": ("std_msgs/Header header", "geometry_msgs/Wrench wrench"),
    "nav_msgs/Path": ("std_msgs/Header header", "geometry_msgs/PoseStamped[] poses"),
    "sensor_msgs/JointState": (
        "std_msgs/Header header",
        "string[] name",
        "float64[] position",
        "float64[] velocity",
        "float64[] effort",
    ),
    "trajectory_msgs/JointTrajectoryPoint": (
        "float64[] positions",
        "float64[] velocities",
        "float64[] accelerations",
        "float64[] effort",
        "builtin_interfaces/Duration time_from_start",
    ),
    "trajectory_msgs/JointTrajectory": (
        "std_msgs/Header header",
        "string[] joint_names",
        "trajectory_msgs/JointTrajectoryPoint[] points",
    ),
}

_SEPARATOR = "=" * 80


def schema_name(short: str) -> str:
    """The ROS 2 name of a type, ``<package>/msg/<Type>``, from its ``<package>/<Type>``."""
    package, name = short.split("/")
    return f"{package}/msg/{name}"


def definition(short: str) -> str:
    """The concatenated definition text of ``short`` (a key of :data:`FIELDS`) with every type it uses."""
    order: list[str] = []

    def visit(name: str) -> None:
        for field in FIELDS[name]:
            used = field.split()[0].removesuffix("[]")
            if "/" in used and used not in order:
                order.append(used)
                visit(used)

    visit(short)
    parts = ["\n".join(FIELDS[short])]
    parts += [f"{_SEPARATOR}\nMSG: {name}\n" + "\n".join(FIELDS[name]) for name in order]
    return "\n".join(parts) + "\n"


def stamp(seconds: float) -> dict[str, int]:
    """A ``builtin_interfaces/Time`` (or ``Duration``) of ``seconds`` >= 0, rounded to the nanosecond."""
    ns = nanoseconds(seconds)
    return {"sec": ns // 1_000_000_000, "nanosec": ns % 1_000_000_000}


def nanoseconds(seconds: float) -> int:
    """``seconds`` >= 0 as whole nanoseconds (MCAP's log times)."""
    if not seconds >= 0.0:
        raise ValueError(f"a ROS time must be >= 0 s, got {seconds!r}")
    return round(seconds * 1e9)


def header(seconds: float, frame_id: str) -> dict[str, Any]:
    """A ``std_msgs/Header`` at ``seconds`` in ``frame_id``."""
    return {"stamp": stamp(seconds), "frame_id": frame_id}


def xyzw(wxyz: npt.ArrayLike) -> np.ndarray:
    """(..., 4) quaternions reordered from (w, x, y, z) to ROS's (x, y, z, w)."""
    return np.roll(np.asarray(wxyz, dtype=float), -1, axis=-1)


def wxyz(xyzw_: npt.ArrayLike) -> np.ndarray:
    """(..., 4) quaternions reordered from ROS's (x, y, z, w) to (w, x, y, z)."""
    return np.roll(np.asarray(xyzw_, dtype=float), 1, axis=-1)


def pose(values: npt.ArrayLike) -> dict[str, Any]:
    """A ``geometry_msgs/Pose`` of a (7,) pose [x, y, z in m, qw, qx, qy, qz]."""
    v = np.asarray(values, dtype=float)
    x, y, z, w = xyzw(v[3:]).tolist()
    return {
        "position": dict(zip("xyz", v[:3].tolist(), strict=True)),
        "orientation": {"x": x, "y": y, "z": z, "w": w},
    }


def pose_stamped(seconds: float, frame_id: str, values: npt.ArrayLike) -> dict[str, Any]:
    """A ``geometry_msgs/PoseStamped`` of a (7,) pose at ``seconds`` in ``frame_id``."""
    return {"header": header(seconds, frame_id), "pose": pose(values)}


def wrench_stamped(seconds: float, frame_id: str, values: npt.ArrayLike) -> dict[str, Any]:
    """A ``geometry_msgs/WrenchStamped`` of a (6,) force [N] and torque [N m] in ``frame_id``."""
    force, torque = np.asarray(values, dtype=float).reshape(2, 3).tolist()
    return {
        "header": header(seconds, frame_id),
        "wrench": {
            "force": dict(zip("xyz", force, strict=True)),
            "torque": dict(zip("xyz", torque, strict=True)),
        },
    }


def joint_state(
    seconds: float, names: tuple[str, ...], positions: npt.ArrayLike, velocities: npt.ArrayLike
) -> dict[str, Any]:
    """A ``sensor_msgs/JointState`` of (j,) positions [rad] and velocities [rad/s], no efforts."""
    return {
        "header": header(seconds, ""),
        "name": list(names),
        "position": np.asarray(positions, dtype=float).tolist(),
        "velocity": np.asarray(velocities, dtype=float).tolist(),
        "effort": [],
    }


def joint_trajectory(
    names: tuple[str, ...], time: npt.ArrayLike, positions: npt.ArrayLike, velocities: npt.ArrayLike
) -> dict[str, Any]:
    """A ``trajectory_msgs/JointTrajectory`` (header stamp 0: start on receipt) of (n,) times from
    the start [s] and (n, j) positions [rad] and velocities [rad/s]."""
    q, v = np.asarray(positions, dtype=float), np.asarray(velocities, dtype=float)
    points = [
        {
            "positions": q[k].tolist(),
            "velocities": v[k].tolist(),
            "accelerations": [],
            "effort": [],
            "time_from_start": stamp(t),
        }
        for k, t in enumerate(np.asarray(time, dtype=float).tolist())
    ]
    return {"header": header(0.0, ""), "joint_names": list(names), "points": points}
