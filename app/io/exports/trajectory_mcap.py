"""A skill's motion as ROS 2 messages in an MCAP file, for Foxglove and ROS 2 tools.

Topics (times from 0 at the motion's start; poses in the ``world`` frame, quaternions x, y, z, w):

- ``/skill/pose`` (``geometry_msgs/msg/PoseStamped``): one message per pose, at its time;
- ``/skill/path`` (``nav_msgs/msg/Path``): one message holding every pose, at time 0;
- ``/skill/joint_trajectory`` (``trajectory_msgs/msg/JointTrajectory``): the arm's joints, one
  message at time 0, one point per pose (positions [rad], velocities [rad/s], ``time_from_start``);
- ``/skill/joint_states`` (``sensor_msgs/msg/JointState``): the same points, one message each at
  its time (for plots).

Metadata records: ``skill`` (name, kind, motion, duration [s], poses) and ``ik`` (the arm, the
worst errors with their phases, the tolerances, whether every pose is within them, a summary
naming the out-of-reach spans).
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from app.io.exports import ros2
from app.io.exports.mcap_writer import Ros2Mcap
from app.io.trajectories import TrajectoryFile, motion_stem
from app.sim.kinematics import JointTrajectory

if TYPE_CHECKING:  # the service imports this module
    from app.service.views import Trajectory

MCAP_MEDIA_TYPE = "application/x-mcap"
#: The frame of the studio's poses.
WORLD = "world"


def encode_trajectory_mcap(
    trajectory: Trajectory, skill_name: str, motion: str, joints: JointTrajectory
) -> TrajectoryFile:
    """The taskspace ``trajectory`` (its ``mean`` rows are the motion's poses) and its ``joints``
    (at the same times) as an MCAP file named after the skill and ``motion``.

    Raises:
        ValueError: The trajectory is not a taskspace one, or ``joints`` has other times.
    """
    if trajectory.kind != "taskspace":
        raise ValueError(f"an MCAP export holds hand poses; this is a {trajectory.kind} trajectory")
    if joints.time.shape != trajectory.time.shape or np.any(joints.time != trajectory.time):
        raise ValueError("the joint trajectory must have the times of the poses")
    out = Ros2Mcap()
    times = trajectory.time.tolist()
    stamped = [ros2.pose_stamped(t, WORLD, pose) for t, pose in zip(times, trajectory.mean, strict=True)]
    for t, message in zip(times, stamped, strict=True):
        out.write("/skill/pose", "geometry_msgs/PoseStamped", t, message)
    out.write("/skill/path", "nav_msgs/Path", 0.0, {"header": ros2.header(0.0, WORLD), "poses": stamped})
    names = joints.joint_names
    message = ros2.joint_trajectory(names, joints.time, joints.positions, joints.velocities)
    out.write("/skill/joint_trajectory", "trajectory_msgs/JointTrajectory", 0.0, message)
    for t, q, v in zip(times, joints.positions, joints.velocities, strict=True):
        out.write("/skill/joint_states", "sensor_msgs/JointState", t, ros2.joint_state(t, names, q, v))
    skill = {"name": skill_name, "kind": trajectory.kind, "motion": motion}
    out.metadata("skill", {**skill, "duration": f"{times[-1]:.17g}", "poses": str(len(times))})
    out.metadata("ik", ik_metadata(joints))
    return TrajectoryFile(f"{motion_stem(skill_name, motion)}.mcap", out.finish(), MCAP_MEDIA_TYPE)


def ik_metadata(joints: JointTrajectory) -> dict[str, str]:
    """The IK report of ``joints`` as text key/value pairs (errors in [m] and [rad])."""
    report = joints.report
    return {
        "arm": joints.arm,
        "worst_position_error": f"{report.worst_position_error:.6g}",
        "worst_position_phase": f"{report.worst_position_phase:.6g}",
        "worst_orientation_error": f"{report.worst_orientation_error:.6g}",
        "worst_orientation_phase": f"{report.worst_orientation_phase:.6g}",
        "position_tolerance": f"{report.position_tolerance:g}",
        "orientation_tolerance": f"{report.orientation_tolerance:g}",
        "within_tolerance": str(report.within_tolerance).lower(),
        "summary": report.summary(),
    }
