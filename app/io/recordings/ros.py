"""Demonstrations of a ROS 2 recording: one topic, the whole recording or segments of it.

A segment is chosen by log time, in [s] after the recording's first message (as a bag player's
timeline shows it), both ends included. A demonstration's times are its samples' header stamps
(``header``, the default) or log times (``log``), in [s] from its first sample; its name is
``<file stem> <topic>``, followed by the segment (``pick /hand_pose 2-5 s``) when one is chosen.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import PurePath
from typing import Any

import numpy as np

from app.io.demos import Demo
from app.io.recordings.checks import demonstration
from app.io.recordings.errors import RecordingError
from app.io.recordings.options import Segment
from app.io.recordings.ros_messages import (
    JOINT_STATE,
    SUPPORTED,
    joint_names,
    joint_positions,
    message_type,
    poses,
    stamp_ns,
)
from app.io.recordings.ros_source import RosRecording


def choose_topic(recording: RosRecording, topic: str | None) -> tuple[str, str]:
    """``(topic, message type)``: ``topic``, or the recording's only PoseStamped or JointState topic.

    Raises:
        RecordingError: An unknown topic or one of another type (the message lists the topics
            with their types), or no topic given where several would do.
    """
    listing = ", ".join(f"{name} ({kind})" for name, kind in sorted(recording.topics.items())) or "none"
    usable = sorted(name for name, kind in recording.topics.items() if message_type(kind) in SUPPORTED)
    if topic is None:
        if len(usable) != 1:
            which = "several" if usable else "none"
            raise RecordingError(
                f"{recording.name!r} has {which} of the topics of {list(SUPPORTED)}: pick a topic; its topics: {listing}"
            )
        topic = usable[0]
    if topic not in recording.topics:
        raise RecordingError(f"{recording.name!r} has no topic {topic!r}; its topics: {listing}")
    kind = message_type(recording.topics[topic])
    if kind not in SUPPORTED:
        raise RecordingError(
            f"topic {topic!r} of {recording.name!r} carries {kind}; demonstrations come from {list(SUPPORTED)}"
        )
    return topic, kind


def load_ros(
    recording: RosRecording,
    topic: str | None = None,
    segments: Sequence[Segment] = (),
    time_base: str = "header",
    joints: Sequence[str] | None = None,
) -> list[Demo]:
    """The demonstrations of one topic: the whole recording, or one per segment.

    Args:
        recording: The open recording.
        topic: A PoseStamped or JointState topic; None for the recording's only one.
        segments: Stretches by log time; empty for the whole recording.
        time_base: ``header`` (header stamps) or ``log`` (log times).
        joints: JointState joints, in the order of the columns; None: those of the first message.

    Returns:
        ``(name, times (n,) [s] from 0, values)``: (n, 7) poses [x, y, z, qw, qx, qy, qz] of a
        PoseStamped topic, (n, j) joint positions [rad or m] of a JointState topic.

    Raises:
        RecordingError: An unknown topic (the topics listed), joints for a pose topic, an
            unknown joint (the joints listed), a segment with fewer than 2 messages, times that
            do not increase.
    """
    topic, kind = choose_topic(recording, topic)
    if joints is not None and kind != JOINT_STATE:
        raise RecordingError(f"joints are picked on a JointState topic; {topic!r} carries {kind}")
    stem = PurePath(recording.name).stem or "recording"
    demos = []
    for segment in segments or (Segment(),):
        where = f"topic {topic!r} of {recording.name!r}" + (f", segment {segment.label}" if segments else "")
        log, messages = _read(recording, topic, segment, where)
        stamps = np.asarray(log if time_base == "log" else [stamp_ns(m) for m in messages], dtype=np.int64)
        times = (stamps - stamps[0]) * 1e-9  # (n,) [s], exact to the nanosecond
        if kind == JOINT_STATE:
            values = joint_positions(messages, joints or joint_names(messages[0]), where)
        else:
            values = poses(messages, where)
        name = f"{stem} {topic}" + (f" {segment.label}" if segments else "")
        demos.append(demonstration(name, times, values, where))
    return demos


def _read(recording: RosRecording, topic: str, segment: Segment, where: str) -> tuple[list[int], list[Any]]:
    """Log times [ns] and messages of ``topic`` within ``segment`` (at least 2)."""
    start = recording.start_ns + round(segment.start * 1e9)
    end = recording.end_ns if segment.end is None else recording.start_ns + round(segment.end * 1e9)
    items = list(recording.messages(topic, start, end))
    if len(items) < 2:
        span = (recording.end_ns - recording.start_ns) * 1e-9
        raise RecordingError(
            f"{where} holds {len(items)} message(s); a demonstration needs 2 or more (the recording lasts {span:g} s)"
        )
    return [ns for ns, _ in items], [message for _, message in items]
