"""A rosbag2 directory (``metadata.yaml`` with sqlite3 or mcap storage), read with ``rosbags``.

Messages are deserialised with the bag's own message definitions where it carries them, else
with the standard ROS 2 (Humble) types, which include ``geometry_msgs`` and ``sensor_msgs``.
"""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path
from typing import Any

from rosbags.highlevel import AnyReader, AnyReaderError
from rosbags.rosbag2 import ReaderError
from rosbags.serde import SerdeError
from rosbags.typesys import Stores, TypesysError, get_typestore

from app.io.recordings.errors import RecordingError
from app.io.recordings.ros_source import RosRecording

#: Errors of ``rosbags`` that mean the bag cannot be read.
BAG_ERRORS = (AnyReaderError, ReaderError, SerdeError, TypesysError, OSError, ValueError, KeyError)


class Rosbag2Recording(RosRecording):
    """An open rosbag2 directory.

    Raises:
        RecordingError: Not a readable rosbag2 directory, or one without messages.
    """

    def __init__(self, path: Path) -> None:
        self.name = str(path)
        try:
            self._reader = AnyReader([path], default_typestore=get_typestore(Stores.ROS2_HUMBLE))
            self._reader.open()
        except BAG_ERRORS as error:
            raise RecordingError(f"cannot read {self.name!r} as a rosbag2 directory: {error}") from error
        if not self._reader.message_count:
            self.close()
            raise RecordingError(f"{self.name!r} holds no messages")
        self.topics = {topic: info.msgtype or "" for topic, info in self._reader.topics.items()}
        self.start_ns, self.end_ns = self._reader.start_time, self._reader.end_time - 1

    def messages(self, topic: str, start_ns: int, end_ns: int) -> Iterator[tuple[int, Any]]:
        connections = [c for c in self._reader.connections if c.topic == topic]
        try:
            for connection, log_ns, raw in self._reader.messages(
                connections, start=start_ns, stop=end_ns + 1
            ):
                yield log_ns, self._reader.deserialize(raw, connection.msgtype)
        except BAG_ERRORS as error:
            raise RecordingError(f"cannot decode topic {topic!r} of {self.name!r}: {error}") from error

    def close(self) -> None:
        self._reader.close()
