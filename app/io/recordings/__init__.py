"""Demonstrations from the formats robot people record: LeRobot v3 datasets, ROS 2 MCAP files and
rosbag2 directories, with joint positions mapped to hand poses by a scene's forward kinematics.

:func:`load_file` (a path: the CLI) and :func:`decode_upload` (an upload's bytes: REST) return
the :data:`app.io.demos.Demo` tuples the skills store; :class:`RecordingOptions` says what to
pick. The readers (:mod:`.lerobot`, :mod:`.ros`, :mod:`.kinematics`) are imported on first use,
since they need the ``formats`` extra and MuJoCo.
"""

from app.io.recordings.errors import JointLimitError, RecordingError
from app.io.recordings.loading import (
    RECORDING_FORMATS,
    UPLOAD_FORMATS,
    decode_recording,
    decode_upload,
    load_file,
)
from app.io.recordings.options import RecordingOptions, Segment

__all__ = [
    "RECORDING_FORMATS",
    "UPLOAD_FORMATS",
    "JointLimitError",
    "RecordingError",
    "RecordingOptions",
    "Segment",
    "decode_recording",
    "decode_upload",
    "load_file",
]
