"""Errors of recordings: what cannot be turned into demonstrations, with what is allowed."""

from __future__ import annotations

from app.io.demos import DemoFileError


class RecordingError(DemoFileError):
    """A recording (LeRobot dataset, MCAP file, rosbag2) that cannot become demonstrations.

    The message names the file, episode, column or topic that is wrong and what is allowed.
    """


class JointLimitError(RecordingError):
    """A joint position outside the joint's range in the scene's model."""
