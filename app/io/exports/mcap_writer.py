"""Writing ROS 2 messages (:mod:`app.io.exports.ros2`) into an MCAP file in memory.

The ``mcap`` and ``mcap-ros2-support`` packages come with the ``formats`` extra; without them
:class:`Ros2Mcap` raises :class:`McapUnavailable`, whose message says what to install.
"""

from __future__ import annotations

import io
from typing import Any

from app.errors import ConflictError
from app.io.exports.ros2 import definition, nanoseconds, schema_name


class McapUnavailable(ConflictError):
    """The MCAP packages are not installed (a 409: the export exists, not on this install)."""


class Ros2Mcap:
    """An MCAP file (``ros2`` profile, CDR messages) being written into memory.

    Each topic's schema is registered with its message type on first use. Log and publish
    times are the messages' times [s] as nanoseconds (since 0 for a trajectory, since the
    simulation's start for a log).
    """

    def __init__(self) -> None:
        try:
            from mcap_ros2.writer import Writer
        except ImportError as error:
            raise McapUnavailable(
                "MCAP export needs the packages mcap and mcap-ros2-support: pip install 'vmp-studio[formats]'"
            ) from error
        self._buffer = io.BytesIO()
        self._writer = Writer(self._buffer)
        self._schemas: dict[str, Any] = {}
        self._sequence = 0

    def write(self, topic: str, message_type: str, seconds: float, message: dict[str, Any]) -> None:
        """Writes ``message`` of type ``message_type`` (``<package>/<Type>``) on ``topic`` at ``seconds``."""
        schema = self._schemas.get(message_type)
        if schema is None:
            schema = self._writer.register_msgdef(schema_name(message_type), definition(message_type))
            self._schemas[message_type] = schema
        self._sequence += 1
        self._writer.write_message(topic, schema, message, nanoseconds(seconds), sequence=self._sequence)

    def metadata(self, name: str, values: dict[str, str]) -> None:
        """A metadata record ``name`` of text key/value pairs."""
        self._writer.add_metadata(name, values)

    def finish(self) -> bytes:
        """The file's bytes (nothing more may be written)."""
        self._writer.finish()
        return self._buffer.getvalue()
