"""ROS 2 message definitions and messages, checked against a peer: rosbags' type stores.

rosbags carries the message definitions of each ROS 2 distribution and its own CDR decoder, so
the definitions must equal its texts, and messages the studio writes must decode with it to the
values they were built from (quaternions back in w, x, y, z order).
"""

from __future__ import annotations

import io

import numpy as np
import pytest
from mcap.reader import make_reader
from rosbags.typesys import Stores, get_typestore

from app.io.exports import ros2
from app.io.exports.mcap_writer import Ros2Mcap
from vmp import quaternion as quat

STORES = (Stores.ROS2_HUMBLE, Stores.ROS2_JAZZY)


@pytest.mark.parametrize("store", STORES, ids=lambda s: s.name)
@pytest.mark.parametrize("short", sorted(ros2.FIELDS))
def test_definitions_are_those_of_ros2(store: Stores, short: str) -> None:
    text, _ = get_typestore(store).generate_msgdef(ros2.schema_name(short), ros_version=2)
    assert ros2.definition(short) == text


def test_quaternions_are_reordered_to_x_y_z_w_and_back() -> None:
    wxyz = quat.exp(np.random.default_rng(0).normal(size=(5, 3)))
    xyzw = ros2.xyzw(wxyz)
    np.testing.assert_array_equal(xyzw[:, 3], wxyz[:, 0])
    np.testing.assert_array_equal(xyzw[:, :3], wxyz[:, 1:])
    np.testing.assert_array_equal(ros2.wxyz(xyzw), wxyz)


def test_times_are_split_into_seconds_and_nanoseconds() -> None:
    assert ros2.stamp(2.5) == {"sec": 2, "nanosec": 500_000_000}
    assert ros2.stamp(1e-9) == {"sec": 0, "nanosec": 1}
    with pytest.raises(ValueError, match="a ROS time must be >= 0 s, got -1"):
        ros2.stamp(-1.0)


def test_written_messages_decode_with_rosbags_to_their_values() -> None:
    pose = np.concatenate([[0.4, -0.2, 0.9], quat.exp([0.3, -0.1, 0.2])])
    wrench = np.array([1.0, -2.0, 3.0, 0.1, 0.2, -0.3])
    names = ("a_joint", "b_joint")
    out = Ros2Mcap()
    out.write("/pose", "geometry_msgs/PoseStamped", 1.25, ros2.pose_stamped(1.25, "world", pose))
    out.write("/wrench", "geometry_msgs/WrenchStamped", 1.25, ros2.wrench_stamped(1.25, "wrist", wrench))
    out.write(
        "/joints", "sensor_msgs/JointState", 1.25, ros2.joint_state(1.25, names, [0.1, 0.2], [1.0, 2.0])
    )
    trajectory = ros2.joint_trajectory(names, [0.0, 0.5], [[0.1, 0.2], [0.3, 0.4]], [[0.0, 0.0], [1.0, 1.0]])
    out.write("/trajectory", "trajectory_msgs/JointTrajectory", 0.0, trajectory)
    store = get_typestore(Stores.ROS2_HUMBLE)
    decoded = {
        channel.topic: (schema.name, message.log_time, store.deserialize_cdr(message.data, schema.name))
        for schema, channel, message in make_reader(io.BytesIO(out.finish())).iter_messages()
    }
    name, log_time, stamped = decoded["/pose"]
    assert (name, log_time) == ("geometry_msgs/msg/PoseStamped", 1_250_000_000)
    assert (stamped.header.stamp.sec, stamped.header.stamp.nanosec, stamped.header.frame_id) == (
        1,
        250_000_000,
        "world",
    )
    p, q = stamped.pose.position, stamped.pose.orientation
    np.testing.assert_array_equal([p.x, p.y, p.z, *ros2.wxyz([q.x, q.y, q.z, q.w])], pose)
    _, _, w = decoded["/wrench"]
    assert w.header.frame_id == "wrist"
    np.testing.assert_array_equal([w.wrench.force.x, w.wrench.force.y, w.wrench.force.z], wrench[:3])
    np.testing.assert_array_equal([w.wrench.torque.x, w.wrench.torque.y, w.wrench.torque.z], wrench[3:])
    _, _, state = decoded["/joints"]
    assert state.name == list(names)
    np.testing.assert_array_equal(state.position, [0.1, 0.2])
    np.testing.assert_array_equal(state.velocity, [1.0, 2.0])
    _, _, joints = decoded["/trajectory"]
    assert joints.joint_names == list(names) and len(joints.points) == 2
    second = joints.points[1]
    np.testing.assert_array_equal(second.positions, [0.3, 0.4])
    np.testing.assert_array_equal(second.velocities, [1.0, 1.0])
    assert (second.time_from_start.sec, second.time_from_start.nanosec) == (0, 500_000_000)
