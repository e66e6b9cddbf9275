"""ROS 2 recordings (MCAP via mcap_ros2, rosbag2 via rosbags in sqlite3 and mcap storage) read back
as demonstrations: poses in the studio's quaternion order, joint positions by name, segments."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from app.io.recordings import RecordingError, RecordingOptions, decode_recording, load_file
from tests.app.io.writers import JOINTS, LOG_START, RosTopics, ros_topics, write_mcap, write_rosbag2


@pytest.fixture(scope="module")
def topics() -> RosTopics:
    return ros_topics(n=40, rate=20.0)


@pytest.fixture(scope="module", params=["mcap", "rosbag2-sqlite3", "rosbag2-mcap"])
def recording(
    request: pytest.FixtureRequest, tmp_path_factory: pytest.TempPathFactory, topics: RosTopics
) -> Path:
    folder = tmp_path_factory.mktemp("ros")
    if request.param == "mcap":
        return write_mcap(folder / "pick.mcap", topics)
    return write_rosbag2(folder / "pick", topics, storage=request.param.split("-")[1])


def studio_order(ros_poses: np.ndarray) -> np.ndarray:
    """(n, 7) [x, y, z, qw, qx, qy, qz] of ROS's [x, y, z, qx, qy, qz, qw]."""
    return ros_poses[:, [0, 1, 2, 6, 3, 4, 5]]


def test_a_pose_topic_gives_positions_and_continuous_wxyz_quaternions_on_header_time(
    recording: Path, topics: RosTopics
) -> None:
    ((name, t, y),) = load_file(recording, RecordingOptions(topic="/hand_pose"))
    assert name == "pick /hand_pose"
    np.testing.assert_array_equal(t, (topics.pose_stamps - topics.pose_stamps[0]) * 1e-9)
    written = studio_order(topics.poses)
    np.testing.assert_array_equal(y[:, :3], written[:, :3])
    flipped = np.arange(len(y)) % 7 == 3
    assert flipped.sum() == 6
    np.testing.assert_allclose(
        y[:, 3:], np.where(flipped[:, None], -1.0, 1.0) * written[:, 3:], rtol=0, atol=1e-15
    )
    assert np.all(np.sum(y[1:, 3:] * y[:-1, 3:], axis=1) > 0)  # no sign jumps
    np.testing.assert_allclose(np.linalg.norm(y[:, 3:], axis=1), 1.0, rtol=0, atol=1e-15)


def test_log_time_is_the_other_time_base(recording: Path, topics: RosTopics) -> None:
    ((_, t, _),) = load_file(recording, RecordingOptions(topic="/hand_pose", time_base="log"))
    np.testing.assert_array_equal(t, (topics.pose_log - topics.pose_log[0]) * 1e-9)
    assert not np.array_equal(t, (topics.pose_stamps - topics.pose_stamps[0]) * 1e-9)


def test_joint_states_by_name_in_the_order_picked(recording: Path, topics: RosTopics) -> None:
    ((_, t, y),) = load_file(recording, RecordingOptions(topic="/joint_states"))
    np.testing.assert_array_equal(y, topics.joints[:, [1, 2, 0]])  # as recorded: elbow, wrist, shoulder
    np.testing.assert_array_equal(t, (topics.joint_stamps - topics.joint_stamps[0]) * 1e-9)
    ((_, _, y),) = load_file(
        recording, RecordingOptions.parse(topic="/joint_states", joints="wrist,shoulder")
    )
    np.testing.assert_array_equal(y, topics.joints[:, [2, 0]])
    assert JOINTS == ["shoulder", "elbow", "wrist"]


def test_segments_by_log_time_after_the_recordings_start_become_demonstrations(
    recording: Path, topics: RosTopics
) -> None:
    """The recording starts at LOG_START (its first message, on /chatter and /hand_pose); poses come
    every 50 ms, so 0.5:1 s holds poses 10 to 20 and 1.2: holds poses 24 to 39."""
    options = RecordingOptions.parse(topic="/hand_pose", segments=["0.5:1", "1.2:"], time_base="log")
    first, second = load_file(recording, options)
    assert (first[0], second[0]) == ("pick /hand_pose 0.5-1 s", "pick /hand_pose 1.2 s-end")
    written = studio_order(topics.poses)
    for (_, t, y), rows in zip((first, second), (range(10, 21), range(24, 40)), strict=True):
        rows = list(rows)
        np.testing.assert_array_equal(y[:, :3], written[rows, :3])
        np.testing.assert_array_equal(t, (topics.pose_log[rows] - topics.pose_log[rows[0]]) * 1e-9)
    assert topics.pose_log[0] == LOG_START


@pytest.mark.parametrize(
    ("options", "message"),
    [
        (
            {"topic": "/camera"},
            r"has no topic '/camera'; its topics: /chatter \(std_msgs/msg/String\), "
            r"/hand_pose \(geometry_msgs/msg/PoseStamped\), /joint_states \(sensor_msgs/msg/JointState\)$",
        ),
        ({}, r"has several of the topics of .*: pick a topic; its topics: /chatter"),
        (
            {"topic": "/chatter"},
            r"topic '/chatter' of .* carries std_msgs/msg/String; demonstrations come from",
        ),
        (
            {"topic": "/joint_states", "joints": "elbow,knee"},
            r"topic '/joint_states' of .*: message 0 has no joint 'knee'; its joints: elbow, wrist, shoulder$",
        ),
        ({"topic": "/hand_pose", "joints": "elbow"}, r"joints are picked on a JointState topic"),
        (
            {"topic": "/hand_pose", "segments": ["5:6"]},
            r"segment 5-6 s holds 0 message\(s\); a demonstration needs 2 or more \(the recording lasts 1\.975 s\)",
        ),
        (
            {"topic": "/hand_pose", "segments": ["3:1"]},
            r"a segment's end must be a number of seconds after its start 3 s",
        ),
        ({"topic": "/hand_pose", "segments": ["2"]}, r"a segment is START:END in seconds"),
        ({"topic": "/hand_pose", "time_base": "timestamp"}, r"one of \['header', 'log'\], got 'timestamp'"),
        ({"topic": "/hand_pose", "columns": ["action"]}, r"columns cannot be chosen for a ROS 2 recording"),
    ],
)
def test_bad_choices_name_the_topics_joints_and_span(
    recording: Path, options: dict[str, object], message: str
) -> None:
    with pytest.raises(RecordingError, match=message):
        load_file(recording, RecordingOptions.parse(**options))  # type: ignore[arg-type]


def test_an_uploaded_mcap_reads_as_the_file_does(tmp_path: Path, topics: RosTopics) -> None:
    path = write_mcap(tmp_path / "pick.mcap", topics)
    options = RecordingOptions(topic="/joint_states")
    ((name, t, y),) = decode_recording("pick.mcap", path.read_bytes(), options)
    ((_, t_file, y_file),) = load_file(path, options)
    assert name == "pick /joint_states"
    np.testing.assert_array_equal(t, t_file)
    np.testing.assert_array_equal(y, y_file)
    with pytest.raises(RecordingError, match=r"cannot read 'junk.mcap' as an MCAP file"):
        decode_recording("junk.mcap", b"not an mcap file at all", options)


def test_stamps_that_go_back_and_broken_quaternions_are_refused(tmp_path: Path, topics: RosTopics) -> None:
    stamps = topics.pose_stamps.copy()
    stamps[6] = stamps[5]
    poses = topics.poses.copy()
    poses[8, 3:] = 0.0  # an unset orientation
    bad = RosTopics(topics.pose_log, stamps, poses, topics.joint_log, topics.joint_stamps, topics.joints)
    path = write_mcap(tmp_path / "bad.mcap", bad)
    with pytest.raises(RecordingError, match=r"message 8 has an orientation of norm 0; a unit quaternion"):
        load_file(path, RecordingOptions(topic="/hand_pose"))
    with pytest.raises(
        RecordingError,
        match=r"topic '/hand_pose' of .*, segment 0-0\.35 s: times must increase strictly, but sample 6",
    ):
        load_file(path, RecordingOptions.parse(topic="/hand_pose", segments=["0:0.35"]))
