"""The execution log of a skill's run (:class:`~app.service.run_log.RecordedRun`) as ROS 2 MCAP.

Topics, one message per sample at its simulation time [s] (the snapshot rate):

- ``/joint_states`` (``sensor_msgs/msg/JointState``): every arm's joints, positions [rad] and
  velocities [rad/s];
- ``/<arm>/hand_pose`` (``geometry_msgs/msg/PoseStamped``): each arm's measured hand-site pose
  in ``world``;
- ``/<arm>/planned_pose`` (``geometry_msgs/msg/PoseStamped``): for the arm that played the
  skill, the pose commanded to its hand (samples before the first command are left out);
- ``/<arm>/wrist_wrench`` (``geometry_msgs/msg/WrenchStamped``): for each arm with wrist
  sensors, force [N] and torque [N m] in the sensor site's frame (``frame_id``).

Metadata record ``run``: skill id, scene, arm, outcome, samples and the earliest samples dropped.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from app.io.exports import ros2
from app.io.exports.mcap_writer import Ros2Mcap
from app.io.exports.trajectory_mcap import MCAP_MEDIA_TYPE, WORLD
from app.io.trajectories import TrajectoryFile

if TYPE_CHECKING:  # the service imports this module
    from app.service.run_log import RecordedRun


def encode_run_mcap(run: RecordedRun) -> TrajectoryFile:
    """``run`` as an MCAP file ``run_skill<id>.mcap``."""
    out = Ros2Mcap()
    times = run.time.tolist()
    for t, q, v in zip(times, run.positions, run.velocities, strict=True):
        out.write("/joint_states", "sensor_msgs/JointState", t, ros2.joint_state(t, run.joint_names, q, v))
    for arm, poses in run.hand_poses.items():
        for t, pose in zip(times, poses, strict=True):
            out.write(f"/{arm}/hand_pose", "geometry_msgs/PoseStamped", t, ros2.pose_stamped(t, WORLD, pose))
    for t, pose in zip(times, run.planned, strict=True):
        if np.all(np.isfinite(pose)):
            out.write(
                f"/{run.arm}/planned_pose", "geometry_msgs/PoseStamped", t, ros2.pose_stamped(t, WORLD, pose)
            )
    for arm, wrenches in run.wrenches.items():
        frame = run.frames[arm]
        for t, wrench in zip(times, wrenches, strict=True):
            out.write(
                f"/{arm}/wrist_wrench",
                "geometry_msgs/WrenchStamped",
                t,
                ros2.wrench_stamped(t, frame, wrench),
            )
    out.metadata(
        "run",
        {
            "skill_id": str(run.skill_id),
            "scene": run.scene,
            "arm": run.arm,
            "outcome": run.outcome,
            "samples": str(len(times)),
            "dropped": str(run.dropped),
        },
    )
    return TrajectoryFile(f"run_skill{run.skill_id}.mcap", out.finish(), MCAP_MEDIA_TYPE)
