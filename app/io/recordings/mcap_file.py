"""An MCAP file of ROS 2 messages (profile ``ros2``, CDR with ``ros2msg`` schemas), read with ``mcap``.

Topics, types and the time span come from the file's summary section; a file without one
(still being written, or written unindexed) is scanned once for them.
"""

from __future__ import annotations

import io
import struct
from collections.abc import Iterator
from pathlib import Path
from typing import IO, Any

from mcap.exceptions import McapError
from mcap.reader import McapReader, make_reader
from mcap_ros2.decoder import DecoderFactory

from app.io.recordings.errors import RecordingError
from app.io.recordings.ros_source import RosRecording

#: What the MCAP reader and the CDR decoder raise on a malformed file.
MCAP_ERRORS = (McapError, OSError, ValueError, EOFError, struct.error, IndexError, KeyError)


class McapRecording(RosRecording):
    """An open MCAP file.

    Args:
        source: The file's path, or its bytes (an upload).
        name: Its name in messages (default: the path).

    Raises:
        RecordingError: Not an MCAP file, or one without messages.
    """

    def __init__(self, source: Path | bytes, name: str | None = None) -> None:
        self.name = name or str(source)
        try:
            self._stream: IO[bytes] = open(source, "rb") if isinstance(source, Path) else io.BytesIO(source)
        except OSError as error:
            raise RecordingError(f"cannot open {self.name!r}: {error.strerror}") from error
        try:
            self._reader: McapReader = make_reader(self._stream, decoder_factories=[DecoderFactory()])
            self._index()
        except RecordingError:
            self.close()
            raise
        except MCAP_ERRORS as error:
            self.close()
            raise RecordingError(f"cannot read {self.name!r} as an MCAP file: {error}") from error

    def _index(self) -> None:
        """Topics, their types and the log-time span, from the summary or by one scan."""
        summary = self._reader.get_summary()
        if summary is not None and summary.statistics is not None:
            self.topics = {
                c.topic: summary.schemas[c.schema_id].name if c.schema_id in summary.schemas else ""
                for c in summary.channels.values()
            }
            self.start_ns, self.end_ns = (
                summary.statistics.message_start_time,
                summary.statistics.message_end_time,
            )
            count = summary.statistics.message_count
        else:
            self.topics, times = {}, []
            for schema, channel, message in self._reader.iter_messages(log_time_order=False):
                self.topics[channel.topic] = schema.name if schema is not None else ""
                times.append(message.log_time)
            count = len(times)
            self.start_ns, self.end_ns = (min(times), max(times)) if times else (0, 0)
        if not count:
            raise RecordingError(f"{self.name!r} holds no messages")

    def messages(self, topic: str, start_ns: int, end_ns: int) -> Iterator[tuple[int, Any]]:
        decoded = self._reader.iter_decoded_messages(
            topics=[topic], starting_at=start_ns, ending_at=end_ns, log_time_order=True
        )
        try:
            for _schema, _channel, message, value in decoded:
                yield message.log_time, value
        except MCAP_ERRORS as error:
            raise RecordingError(f"cannot decode topic {topic!r} of {self.name!r}: {error}") from error

    def close(self) -> None:
        self._stream.close()
