"""ROS 2 messages as rows of values: ``PoseStamped`` poses and ``JointState`` joint positions.

Both readers (MCAP through ``mcap_ros2``, rosbag2 through ``rosbags``) decode a message into an
object with the message's field names, which is all these functions use. A ROS quaternion is
stored (x, y, z, w); the studio's poses are [x, y, z, qw, qx, qy, qz] (:mod:`vmp.quaternion`).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from app.io.recordings.errors import RecordingError
from vmp import quaternion as quat

POSE_STAMPED = "geometry_msgs/msg/PoseStamped"
JOINT_STATE = "sensor_msgs/msg/JointState"
#: Message types that become demonstrations.
SUPPORTED = (POSE_STAMPED, JOINT_STATE)
#: Largest |norm - 1| of a recorded quaternion that is normalised rather than refused.
QUATERNION_TOLERANCE = 1e-2


def message_type(name: str) -> str:
    """``geometry_msgs/msg/PoseStamped`` for that name or its short form ``geometry_msgs/PoseStamped``."""
    package, _, rest = name.partition("/")
    return f"{package}/msg/{rest}" if rest and "/" not in rest else name


def stamp_ns(message: Any) -> int:
    """The header stamp of ``message`` in [ns]."""
    stamp = message.header.stamp
    return int(stamp.sec) * 1_000_000_000 + int(stamp.nanosec)


def poses(messages: Sequence[Any], where: str) -> np.ndarray:
    """(n, 7) poses [x, y, z, qw, qx, qy, qz] of ``PoseStamped`` messages, quaternions continuous.

    Each quaternion is normalised and its sign chosen so consecutive ones have dot products >= 0.

    Raises:
        RecordingError: A quaternion whose norm differs from 1 by more than
            :data:`QUATERNION_TOLERANCE` (the message names it and its norm).
    """
    rows = np.array(
        [
            (
                p.position.x,
                p.position.y,
                p.position.z,
                p.orientation.w,
                p.orientation.x,
                p.orientation.y,
                p.orientation.z,
            )
            for p in (m.pose for m in messages)
        ],
        dtype=float,
    ).reshape(len(messages), 7)
    norms = np.linalg.norm(rows[:, 3:], axis=1)  # (n,)
    bad = np.flatnonzero(~(np.abs(norms - 1.0) <= QUATERNION_TOLERANCE))
    if len(bad):
        raise RecordingError(
            f"{where}: message {bad[0]} has an orientation of norm {norms[bad[0]]:.6g}; "
            f"a unit quaternion (norm 1 within {QUATERNION_TOLERANCE:g}) is needed"
        )
    rows[:, 3:] = quat.make_continuous(rows[:, 3:] / norms[:, None])
    return rows


def joint_names(message: Any) -> tuple[str, ...]:
    """The joint names of a ``JointState`` message, in its order."""
    return tuple(str(name) for name in message.name)


def joint_positions(messages: Sequence[Any], joints: Sequence[str], where: str) -> np.ndarray:
    """(n, j) positions [rad or m] of the ``joints`` in each ``JointState`` message, by name.

    Raises:
        RecordingError: A message lacks a joint (the message lists the joints it has) or has
            fewer positions than names.
    """
    rows = np.empty((len(messages), len(joints)))
    for i, message in enumerate(messages):
        names = joint_names(message)
        position = np.asarray(message.position, dtype=float)
        if len(position) != len(names):
            raise RecordingError(
                f"{where}: message {i} names {len(names)} joints but has {len(position)} positions"
            )
        column = {name: k for k, name in enumerate(names)}
        for j, joint in enumerate(joints):
            if joint not in column:
                raise RecordingError(
                    f"{where}: message {i} has no joint {joint!r}; its joints: {', '.join(names) or 'none'}"
                )
            rows[i, j] = position[column[joint]]
    return rows
