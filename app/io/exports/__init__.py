"""Skills out, to where robots run them: joint trajectories and ROS 2 MCAP files.

Task-space CSV/NPZ/JSON files are :mod:`app.io.trajectories`; this package adds an arm's joint
trajectory as CSV/NPZ/JSON (:mod:`~app.io.exports.joint_files`), the motion with its joints as
ROS 2 messages in MCAP (:mod:`~app.io.exports.trajectory_mcap`) and the execution log of the
last run in the simulation (:mod:`~app.io.exports.run_mcap`), from the message definitions of
:mod:`~app.io.exports.ros2`.
"""

from app.io.exports.joint_files import JOINT_FORMATS, JointFormat, encode_joints, report_dict
from app.io.exports.mcap_writer import McapUnavailable
from app.io.exports.run_mcap import encode_run_mcap
from app.io.exports.trajectory_mcap import MCAP_MEDIA_TYPE, encode_trajectory_mcap

__all__ = [
    "JOINT_FORMATS",
    "MCAP_MEDIA_TYPE",
    "JointFormat",
    "McapUnavailable",
    "encode_joints",
    "encode_run_mcap",
    "encode_trajectory_mcap",
    "report_dict",
]
