"""Small recordings written in the real formats: LeRobot v3 with pyarrow, MCAP with mcap_ros2,
rosbag2 with rosbags (sqlite3 or mcap storage). Each writer returns what it wrote, for the tests
to compare with what the readers give back.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq

# ---------------------------------------------------------------------------------- LeRobot v3
STATE_NAMES = ["x", "y", "z", "gripper"]


@dataclass
class LeRobotEpisodes:
    """What a dataset holds, per episode: float32 timestamps (n,), states (n, d), actions (n, 2).

    States of d = 4 are named :data:`STATE_NAMES` in info.json, others are not named.
    """

    fps: float
    timestamps: list[np.ndarray] = field(default_factory=list)
    states: list[np.ndarray] = field(default_factory=list)
    actions: list[np.ndarray] = field(default_factory=list)


def lerobot_episodes(lengths: list[int], fps: float = 10.0, seed: int = 0) -> LeRobotEpisodes:
    """Episodes of the given lengths with random float32 states and actions."""
    rng = np.random.default_rng(seed)
    episodes = LeRobotEpisodes(fps)
    for n in lengths:
        episodes.timestamps.append((np.arange(n) / fps).astype(np.float32))
        episodes.states.append(rng.uniform(-1, 1, (n, len(STATE_NAMES))).astype(np.float32))
        episodes.actions.append(rng.uniform(-1, 1, (n, 2)).astype(np.float32))
    return episodes


def write_lerobot(root: Path, episodes: LeRobotEpisodes, files: int = 2, version: str = "v3.0") -> Path:
    """A LeRobot v3 dataset at ``root``: its episodes split over ``files`` frame files (and as many
    episode-record files) in chunk 0. ``observation.state`` is stored as fixed-size lists,
    ``action`` as variable-size lists, as both occur."""
    count = len(episodes.states)
    groups = np.array_split(np.arange(count), files)
    index, records = 0, []
    for file, group in enumerate(groups):
        frames: dict[str, list[object]] = {
            k: [] for k in ("index", "episode_index", "frame_index", "timestamp")
        }
        states, actions = [], []
        for e in group:
            n = len(episodes.states[e])
            frames["index"] += list(range(index, index + n))
            frames["episode_index"] += [int(e)] * n
            frames["frame_index"] += list(range(n))
            frames["timestamp"] += episodes.timestamps[e].tolist()
            states.append(episodes.states[e])
            actions.append(episodes.actions[e])
            records.append((int(e), n, file, index))
            index += n
        state = np.concatenate(states)
        table = pa.table(
            {
                "observation.state": pa.FixedSizeListArray.from_arrays(
                    pa.array(state.ravel()), state.shape[1]
                ),
                "action": pa.array([row.tolist() for row in np.concatenate(actions)], pa.list_(pa.float32())),
                "timestamp": pa.array(frames["timestamp"], pa.float32()),
                "frame_index": pa.array(frames["frame_index"], pa.int64()),
                "episode_index": pa.array(frames["episode_index"], pa.int64()),
                "index": pa.array(frames["index"], pa.int64()),
                "task_index": pa.array([0] * len(state), pa.int64()),
            }
        )
        write_table(table, root / f"data/chunk-000/file-{file:03d}.parquet")
    for file, group in enumerate(np.array_split(np.array(records, dtype=np.int64), files)):
        write_table(
            pa.table(
                {
                    "episode_index": group[:, 0],
                    "tasks": [["pick"]] * len(group),
                    "length": group[:, 1],
                    "data/chunk_index": np.zeros(len(group), np.int64),
                    "data/file_index": group[:, 2],
                    "dataset_from_index": group[:, 3],
                    "dataset_to_index": group[:, 3] + group[:, 1],
                }
            ),
            root / f"meta/episodes/chunk-000/file-{file:03d}.parquet",
        )
    (root / "meta/info.json").write_text(json.dumps(lerobot_info(episodes, index, version), indent=2))
    return root


def lerobot_info(episodes: LeRobotEpisodes, frames: int, version: str = "v3.0") -> dict[str, object]:
    """``meta/info.json`` of the dataset ``write_lerobot`` writes."""
    scalar = {"shape": [1], "names": None}
    width = episodes.states[0].shape[1]
    names = STATE_NAMES if width == len(STATE_NAMES) else None
    return {
        "codebase_version": version,
        "robot_type": "test_arm",
        "total_episodes": len(episodes.states),
        "total_frames": frames,
        "total_tasks": 1,
        "chunks_size": 1000,
        "fps": episodes.fps,
        "splits": {"train": f"0:{len(episodes.states)}"},
        "data_path": "data/chunk-{chunk_index:03d}/file-{file_index:03d}.parquet",
        "video_path": "videos/{video_key}/chunk-{chunk_index:03d}/file-{file_index:03d}.mp4",
        "features": {
            "observation.state": {"dtype": "float32", "shape": [width], "names": names},
            "action": {"dtype": "float32", "shape": [2], "names": {"motors": ["left", "right"]}},
            "observation.images.top": {"dtype": "video", "shape": [3, 48, 64], "names": ["c", "h", "w"]},
            "timestamp": {"dtype": "float32", **scalar},
            "frame_index": {"dtype": "int64", **scalar},
            "episode_index": {"dtype": "int64", **scalar},
            "index": {"dtype": "int64", **scalar},
            "task_index": {"dtype": "int64", **scalar},
        },
    }


def write_table(table: pa.Table, path: Path) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    pq.write_table(table, path)


# ---------------------------------------------------------------------------------- ROS 2
SEPARATOR = "=" * 80 + "\n"
HEADER = "MSG: std_msgs/Header\nbuiltin_interfaces/Time stamp\nstring frame_id\n"
TIME = "MSG: builtin_interfaces/Time\nint32 sec\nuint32 nanosec\n"
#: ROS 2 message definitions (``ros2msg``), with their dependencies, as recorders embed them.
DEFINITIONS = {
    "geometry_msgs/msg/PoseStamped": SEPARATOR.join(
        [
            "std_msgs/Header header\ngeometry_msgs/Pose pose\n",
            HEADER,
            TIME,
            "MSG: geometry_msgs/Pose\nPoint position\nQuaternion orientation\n",
            "MSG: geometry_msgs/Point\nfloat64 x\nfloat64 y\nfloat64 z\n",
            "MSG: geometry_msgs/Quaternion\nfloat64 x 0\nfloat64 y 0\nfloat64 z 0\nfloat64 w 1\n",
        ]
    ),
    "sensor_msgs/msg/JointState": SEPARATOR.join(
        [
            "std_msgs/Header header\nstring[] name\nfloat64[] position\nfloat64[] velocity\nfloat64[] effort\n",
            HEADER,
            TIME,
        ]
    ),
    "std_msgs/msg/String": "string data\n",
}
#: Log time of a recording's first message [ns] (a wall clock in 2024).
LOG_START = 1_700_000_000_000_000_000
#: Header stamps run on another clock: [ns] of the first message.
STAMP_START = 5_000_000_123
JOINTS = ["shoulder", "elbow", "wrist"]


@dataclass
class RosTopics:
    """What a recording holds: per topic, log times [ns], header stamps [ns] and the values.

    ``poses`` are (n, 7) [x, y, z, qx, qy, qz, qw] as ROS stores them; ``joints`` (n, j)
    positions of ``joint_names``, recorded with the first name moved last (for :data:`JOINTS`:
    ``elbow, wrist, shoulder``).
    """

    pose_log: np.ndarray
    pose_stamps: np.ndarray
    poses: np.ndarray
    joint_log: np.ndarray
    joint_stamps: np.ndarray
    joints: np.ndarray
    joint_names: list[str] = field(default_factory=lambda: list(JOINTS))

    def recorded_order(self) -> list[int]:
        """Column indices of ``joints`` in the order the messages name them."""
        return [*range(1, len(self.joint_names)), 0]


def ros_topics(n: int = 40, rate: float = 20.0) -> RosTopics:
    """``n`` poses and joint states at ``rate`` [Hz]; every 7th quaternion has its sign flipped
    (the same rotation) and header stamps jitter a little behind the log times."""
    k = np.arange(n)
    step = round(1e9 / rate)
    angle = np.linspace(0.0, 2.5, n)  # [rad] about z
    q = np.column_stack([np.zeros(n), np.zeros(n), np.sin(angle / 2), np.cos(angle / 2)])  # x, y, z, w
    q[k % 7 == 3] *= -1.0
    poses = np.column_stack([0.3 + 0.01 * k, -0.2 + 0.005 * k, 0.9 - 0.002 * k, q])
    jitter = (k * 7919) % 1000  # [ns]
    joints = np.column_stack([0.1 * np.sin(angle), 0.5 + 0.2 * angle, -0.3 + 0.1 * angle])
    return RosTopics(
        pose_log=LOG_START + k * step,
        pose_stamps=STAMP_START + k * step - jitter,
        poses=poses,
        joint_log=LOG_START + k * step + step // 2,
        joint_stamps=STAMP_START + k * step + step // 2,
        joints=joints,
    )


def pose_message(stamp: int, pose: np.ndarray) -> dict[str, object]:
    x, y, z, qx, qy, qz, qw = (float(v) for v in pose)
    return {
        "header": header(stamp, "world"),
        "pose": {"position": {"x": x, "y": y, "z": z}, "orientation": {"x": qx, "y": qy, "z": qz, "w": qw}},
    }


def joint_message(stamp: int, positions: np.ndarray, topics: RosTopics) -> dict[str, object]:
    """A JointState naming the joints in :meth:`RosTopics.recorded_order`."""
    order = topics.recorded_order()
    return {
        "header": header(stamp, ""),
        "name": [topics.joint_names[i] for i in order],
        "position": [float(positions[i]) for i in order],
        "velocity": [],
        "effort": [],
    }


def header(stamp: int, frame: str) -> dict[str, object]:
    return {"stamp": {"sec": stamp // 1_000_000_000, "nanosec": stamp % 1_000_000_000}, "frame_id": frame}


def write_mcap(path: Path, topics: RosTopics) -> Path:
    """An MCAP file (profile ros2) with ``/hand_pose``, ``/joint_states`` and ``/chatter`` topics."""
    from mcap_ros2.writer import Writer

    with path.open("wb") as stream:
        writer = Writer(stream)
        schemas = {name: writer.register_msgdef(name, text) for name, text in DEFINITIONS.items()}
        for log, stamp, pose in zip(topics.pose_log, topics.pose_stamps, topics.poses, strict=True):
            writer.write_message(
                "/hand_pose",
                schemas["geometry_msgs/msg/PoseStamped"],
                pose_message(int(stamp), pose),
                int(log),
            )
        for log, stamp, joints in zip(topics.joint_log, topics.joint_stamps, topics.joints, strict=True):
            writer.write_message(
                "/joint_states",
                schemas["sensor_msgs/msg/JointState"],
                joint_message(int(stamp), joints, topics),
                int(log),
            )
        writer.write_message("/chatter", schemas["std_msgs/msg/String"], {"data": "hello"}, LOG_START)
        writer.finish()
    return path


def write_rosbag2(path: Path, topics: RosTopics, storage: str = "sqlite3") -> Path:
    """A rosbag2 directory with the topics of :func:`write_mcap`, in ``sqlite3`` or ``mcap`` storage."""
    from rosbags.rosbag2 import StoragePlugin, Writer
    from rosbags.typesys import Stores, get_typestore

    store = get_typestore(Stores.ROS2_HUMBLE)
    types = store.types
    Header, Time = types["std_msgs/msg/Header"], types["builtin_interfaces/msg/Time"]
    PoseStamped, Pose = types["geometry_msgs/msg/PoseStamped"], types["geometry_msgs/msg/Pose"]
    Point, Quaternion = types["geometry_msgs/msg/Point"], types["geometry_msgs/msg/Quaternion"]
    JointState, String = types["sensor_msgs/msg/JointState"], types["std_msgs/msg/String"]

    def stamped(stamp: int, frame: str) -> object:
        return Header(stamp=Time(sec=stamp // 1_000_000_000, nanosec=stamp % 1_000_000_000), frame_id=frame)

    plugin = StoragePlugin.MCAP if storage == "mcap" else StoragePlugin.SQLITE3
    with Writer(path, version=9, storage_plugin=plugin) as writer:
        pose_topic = writer.add_connection("/hand_pose", PoseStamped.__msgtype__, typestore=store)
        joint_topic = writer.add_connection("/joint_states", JointState.__msgtype__, typestore=store)
        chatter = writer.add_connection("/chatter", String.__msgtype__, typestore=store)
        writer.write(chatter, LOG_START, store.serialize_cdr(String(data="hello"), String.__msgtype__))
        for log, stamp, pose in zip(topics.pose_log, topics.pose_stamps, topics.poses, strict=True):
            x, y, z, qx, qy, qz, qw = (float(v) for v in pose)
            message = PoseStamped(
                header=stamped(int(stamp), "world"),
                pose=Pose(position=Point(x=x, y=y, z=z), orientation=Quaternion(x=qx, y=qy, z=qz, w=qw)),
            )
            writer.write(pose_topic, int(log), store.serialize_cdr(message, PoseStamped.__msgtype__))
        empty = np.zeros(0)
        for log, stamp, joints in zip(topics.joint_log, topics.joint_stamps, topics.joints, strict=True):
            order = topics.recorded_order()
            message = JointState(
                header=stamped(int(stamp), ""),
                name=[topics.joint_names[i] for i in order],
                position=np.asarray(joints)[order],
                velocity=empty,
                effort=empty,
            )
            writer.write(joint_topic, int(log), store.serialize_cdr(message, JointState.__msgtype__))
    return path
