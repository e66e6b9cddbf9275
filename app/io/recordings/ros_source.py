"""A ROS 2 recording as the loader sees it: its topics, its time span, decoded messages by topic."""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Iterator
from types import TracebackType
from typing import Any


class RosRecording(ABC):
    """An open recording (an MCAP file or a rosbag2 directory); close it when done.

    Attributes:
        name: The file or directory, for messages.
        topics: Message type (``geometry_msgs/msg/PoseStamped``, ...) by topic.
        start_ns: Log time of its first message in [ns].
        end_ns: Log time of its last message in [ns].
    """

    name: str
    topics: dict[str, str]
    start_ns: int
    end_ns: int

    @abstractmethod
    def messages(self, topic: str, start_ns: int, end_ns: int) -> Iterator[tuple[int, Any]]:
        """``(log time [ns], decoded message)`` of ``topic`` logged in [start_ns, end_ns], in log-time order.

        Raises:
            RecordingError: A message that cannot be read or decoded.
        """

    @abstractmethod
    def close(self) -> None:
        """Release the file."""

    def __enter__(self) -> RosRecording:
        return self

    def __exit__(
        self, kind: type[BaseException] | None, error: BaseException | None, trace: TracebackType | None
    ) -> None:
        self.close()
