"""Exports of the bundled reach skill: every format read back equals the exported arrays.

Task-space files are read with csv/numpy/json, MCAP files with the ``mcap`` reader and
``mcap_ros2``'s decoder (quaternions converted back from x, y, z, w). A sample's velocity by
finite differences is checked against the model's own velocity of the mean.
"""

from __future__ import annotations

import csv
import io
import json
from collections.abc import Iterator
from pathlib import Path

import numpy as np
import pytest
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory

from app.errors import ConflictError
from app.io.exports import ros2
from app.io.recordings import RecordingOptions, decode_recording
from app.seed import EXAMPLES
from app.service.events import Events
from app.service.exports import MAX_RATE, Exports, export_times, finite_velocity
from app.service.skills import MAX_STEPS, Skills
from app.skills import ViaPointRecord
from app.store import Store
from vmp import quaternion as quat
from vmp.exceptions import ConfigError

RATE = 50.0  # [Hz]


@pytest.fixture(scope="module")
def service(tmp_path_factory: pytest.TempPathFactory) -> Iterator[tuple[Skills, Exports, int]]:
    """The skills and exports services over a fresh store holding the fitted reach skill."""
    store = Store(Path(tmp_path_factory.mktemp("exports")) / "s.db")
    skills = Skills(store, Events())
    skill = skills.create(
        "reach to the gap", {"kind": "taskspace", "n_kernels": 20}, scene="reach", arm="right"
    )
    with np.load(EXAMPLES) as data:
        demos = [
            (f"reach {i}", t, p)
            for i, (t, p) in enumerate(zip(data["reach_times"], data["reach_poses"], strict=True))
        ]
    skills.add_demonstrations(skill.id, demos, source="bundled")
    skills.fit(skill.id)
    yield skills, Exports(skills), skill.id
    store.close()


def read_mcap(content: bytes) -> tuple[dict[str, list[tuple[int, object]]], dict[str, dict[str, str]]]:
    """Decoded messages by topic as (log time [ns], message), and the metadata records."""
    reader = make_reader(io.BytesIO(content), decoder_factories=[DecoderFactory()])
    topics: dict[str, list[tuple[int, object]]] = {}
    for _, channel, message, decoded in reader.iter_decoded_messages():
        topics.setdefault(channel.topic, []).append((message.log_time, decoded))
    metadata = {record.name: dict(record.metadata) for record in reader.iter_metadata()}
    return topics, metadata


def pose_of(message: object) -> np.ndarray:
    """(7,) [x, y, z, qw, qx, qy, qz] of a decoded geometry_msgs/Pose."""
    p, q = message.position, message.orientation  # type: ignore[attr-defined]
    return np.array([p.x, p.y, p.z, *ros2.wxyz([q.x, q.y, q.z, q.w])])


def test_export_times_step_at_the_rate_and_end_at_the_duration() -> None:
    times = export_times(2.5686, 100.0)
    assert len(times) == 258 and times[-1] == 2.5686
    np.testing.assert_allclose(np.diff(times[:-1]), 0.01, rtol=1e-12)
    assert 0.0 < times[-1] - times[-2] <= 0.01
    np.testing.assert_array_equal(export_times(2.0, 4.0), [0.0, 0.25, 0.5, 0.75, 1.0, 1.25, 1.5, 1.75, 2.0])
    with pytest.raises(ConfigError, match=rf"rate must be a number in \(0, {MAX_RATE:g}\] Hz, got 0"):
        export_times(2.0, 0)
    with pytest.raises(
        ConfigError,
        match=rf"gives 12001 poses; an export holds at most {MAX_STEPS}: choose a rate of at most 833.25 Hz",
    ):
        export_times(12.0, 1000.0)


def test_finite_differences_match_the_models_velocity(service) -> None:
    skills, _, skill_id = service
    turning = skills.duplicate(skill_id, "turning reach").id
    upright = skills.mean(turning, [0.5])[0, 3:]
    turned = quat.multiply(quat.exp([0.0, 0.0, 0.5]), upright)  # 28.6 degrees about z at phase 0.5
    skills.add_via_point(turning, ViaPointRecord(phase=0.5, orientation=tuple(turned)))
    times = export_times(skills.get(turning).duration, 1000.0)
    mean = skills.motion(turning, 1.0 - times / times[-1])
    velocity = finite_velocity("taskspace", mean.time, mean.mean)
    for part in (slice(0, 3), slice(3, 6)):  # linear [m/s], angular [rad/s]
        speed = np.linalg.norm(mean.velocity[:, part], axis=1).max()
        error = np.linalg.norm(velocity[:, part] - mean.velocity[:, part], axis=1).max()
        assert speed > 0.1 and error < 0.01 * speed, (part, speed, error)


@pytest.mark.parametrize("fmt", ["csv", "npz", "json"])
@pytest.mark.parametrize("kind", ["mean", "sample"])
def test_task_space_files_hold_the_motion(service, fmt: str, kind: str) -> None:
    skills, exports, skill_id = service
    exported = exports.export(skill_id, fmt, RATE, kind, seed=7)
    motion = exports.motion(skill_id, RATE, kind, seed=7)
    stem = "reach_to_the_gap" if kind == "mean" else "reach_to_the_gap_sample_7"
    assert exported.file.filename == f"{stem}.{fmt}" and exported.report is None
    if fmt == "csv":
        rows = list(csv.reader(io.StringIO(exported.file.content.decode())))
        assert rows[0][:9] == ["phase", "time", "x", "y", "z", "qw", "qx", "qy", "qz"]
        table = np.array(rows[1:], dtype=float)
        arrays = {
            "phase": table[:, 0],
            "time": table[:, 1],
            "mean": table[:, 2:9],
            "velocity": table[:, 9:15],
        }
    elif fmt == "npz":
        with np.load(io.BytesIO(exported.file.content), allow_pickle=False) as data:
            arrays = {name: data[name] for name in ("phase", "time", "mean", "velocity")}
            assert str(data["motion"]) == ("mean" if kind == "mean" else "sample 7")
    else:
        body = json.loads(exported.file.content)
        assert body["motion"] == ("mean" if kind == "mean" else "sample 7")
        arrays = {name: np.asarray(body[name]) for name in ("phase", "time", "mean", "velocity")}
    for name, value in arrays.items():
        np.testing.assert_array_equal(value, getattr(motion, name), err_msg=name)
    np.testing.assert_array_equal(arrays["time"], export_times(skills.get(skill_id).duration, RATE))
    if kind == "sample":  # the sample the model draws with this seed at these phases
        np.testing.assert_array_equal(arrays["mean"], skills.model(skill_id).sample(arrays["phase"], 1, 7)[0])
    else:
        np.testing.assert_array_equal(arrays["mean"], skills.mean(skill_id, arrays["phase"]))


@pytest.mark.parametrize("fmt", ["joints-csv", "joints-npz", "joints-json"])
def test_joint_files_hold_the_joint_trajectory(service, fmt: str) -> None:
    _, exports, skill_id = service
    exported = exports.export(skill_id, fmt, RATE)
    joints = exports.joints(skill_id, RATE)
    assert exported.file.filename == f"reach_to_the_gap_joints.{fmt.removeprefix('joints-')}"
    assert exported.report == joints.report and joints.report.within_tolerance
    names = list(joints.joint_names)
    if fmt == "joints-csv":
        rows = list(csv.reader(io.StringIO(exported.file.content.decode())))
        assert rows[0] == ["time", "phase", *names, *(f"{n}.velocity" for n in names)]
        table = np.array(rows[1:], dtype=float)
        arrays = {
            "time": table[:, 0],
            "phase": table[:, 1],
            "positions": table[:, 2:9],
            "velocities": table[:, 9:],
        }
    elif fmt == "joints-npz":
        with np.load(io.BytesIO(exported.file.content), allow_pickle=False) as data:
            arrays = {
                name: data[name] for name in ("time", "phase", "positions", "velocities", "limits", "poses")
            }
            assert list(data["joint_names"]) == names and str(data["arm"]) == "right"
            assert json.loads(str(data["report"]))["within_tolerance"] is True
    else:
        body = json.loads(exported.file.content)
        assert body["joint_names"] == names and body["arm"] == "right" and body["motion"] == "mean"
        assert body["report"]["worst_position_error"] == joints.report.worst_position_error
        arrays = {
            name: np.asarray(body[name])
            for name in ("time", "phase", "positions", "velocities", "limits", "poses")
        }
    for name, value in arrays.items():
        np.testing.assert_array_equal(value, getattr(joints, name), err_msg=name)


def test_the_mcap_file_holds_poses_path_and_joint_trajectory(service) -> None:
    _, exports, skill_id = service
    exported = exports.export(skill_id, "mcap", RATE)
    motion, joints = exports.motion(skill_id, RATE), exports.joints(skill_id, RATE)
    assert (
        exported.file.filename == "reach_to_the_gap.mcap" and exported.file.media_type == "application/x-mcap"
    )
    topics, metadata = read_mcap(exported.file.content)
    n = len(motion.time)
    assert {topic: len(messages) for topic, messages in topics.items()} == {
        "/skill/pose": n,
        "/skill/path": 1,
        "/skill/joint_trajectory": 1,
        "/skill/joint_states": n,
    }
    poses = np.array([pose_of(m.pose) for _, m in topics["/skill/pose"]])
    np.testing.assert_array_equal(poses, motion.mean)
    np.testing.assert_array_equal([t for t, _ in topics["/skill/pose"]], np.round(motion.time * 1e9))
    stamps = [m.header.stamp.sec + m.header.stamp.nanosec * 1e-9 for _, m in topics["/skill/pose"]]
    np.testing.assert_allclose(stamps, motion.time, atol=1e-9)
    assert {m.header.frame_id for _, m in topics["/skill/pose"]} == {"world"}
    ((_, path),) = topics["/skill/path"]
    np.testing.assert_array_equal([pose_of(p.pose) for p in path.poses], motion.mean)
    ((_, trajectory),) = topics["/skill/joint_trajectory"]
    assert trajectory.joint_names == list(joints.joint_names)
    np.testing.assert_array_equal([p.positions for p in trajectory.points], joints.positions)
    np.testing.assert_array_equal([p.velocities for p in trajectory.points], joints.velocities)
    from_start = [p.time_from_start.sec + p.time_from_start.nanosec * 1e-9 for p in trajectory.points]
    np.testing.assert_allclose(from_start, joints.time, atol=1e-9)
    states = np.array([m.position for _, m in topics["/skill/joint_states"]])
    np.testing.assert_array_equal(states, joints.positions)
    assert metadata["skill"]["motion"] == "mean" and metadata["skill"]["poses"] == str(n)
    assert metadata["ik"]["within_tolerance"] == "true" and metadata["ik"]["arm"] == "right"
    assert float(metadata["ik"]["worst_position_error"]) == pytest.approx(
        joints.report.worst_position_error, rel=1e-5
    )


@pytest.mark.parametrize("place", [{}, {"scene": "hit_ball", "arm": "right"}], ids=["no arm", "an arm"])
def test_a_position_skill_has_no_joints_nor_mcap(service, place: dict) -> None:
    skills, exports, _ = service
    config = {"kind": "position", "n_dims": 2, "n_kernels": 5, "elementary": "linear"}
    path = skills.create(f"path {len(place)}", config, **place)
    t = np.linspace(0.0, 20.0, 50)
    skills.add_demonstrations(path.id, [("line", t, np.column_stack([t, t**2]))])
    skills.fit(path.id)
    for fmt in ("joints-csv", "joints-npz", "joints-json", "mcap"):
        with pytest.raises(
            ConflictError, match=f"'path {len(place)}' is a position skill: its values are not hand poses"
        ):
            exports.export(path.id, fmt, RATE)
    assert exports.export(path.id, "csv", RATE).file.content.startswith(b"phase,time,y0,y1,vy0,vy1,sy0,sy1\n")
    with pytest.raises(ConfigError, match=r"choose a rate of at most 499\.95 Hz"):
        exports.export(path.id, "csv", 600.0)


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (("xlsx", RATE, "mean", 0), "format must be one of"),
        (("csv", 0.0, "mean", 0), r"rate must be a number in \(0, 1000\] Hz, got 0.0"),
        (("csv", 2000.0, "mean", 0), r"rate must be a number in \(0, 1000\] Hz, got 2000.0"),
        (("csv", RATE, "median", 0), r"kind must be one of \['mean', 'sample'\], got 'median'"),
        (("csv", RATE, "sample", -1), "seed must be an integer >= 0, got -1"),
    ],
)
def test_bad_parameters_name_the_value_and_the_range(service, args: tuple, message: str) -> None:
    _, exports, skill_id = service
    with pytest.raises(ConfigError, match=message):
        exports.export(skill_id, *args)


def test_an_unfitted_skill_is_a_conflict(service) -> None:
    skills, exports, _ = service
    fresh = skills.create("not fitted", {"kind": "taskspace"}, scene="reach", arm="right")
    with pytest.raises(ConflictError, match="not fitted yet"):
        exports.export(fresh.id, "joints-csv", RATE)


def test_a_skill_without_a_scene_is_solved_on_the_default_scenes_robot(service) -> None:
    skills, exports, skill_id = service
    placeless = skills.create("reach anywhere", {"kind": "taskspace", "n_kernels": 20})
    assert (placeless.scene, placeless.arm) == (None, "right")
    with np.load(EXAMPLES) as data:
        skills.add_demonstrations(placeless.id, [("reach", data["reach_times"][0], data["reach_poses"][0])])
    skills.fit(placeless.id)
    joints = exports.joints(placeless.id, RATE)
    assert joints.arm == "right" and joints.report.within_tolerance
    assert joints.joint_names == exports.joints(skill_id, RATE).joint_names  # the reach scene's humanoid


def test_an_exported_mcap_imports_back_as_the_motion(service) -> None:
    """The studio's own recording reader is a second reader of the file: its poses topic gives
    the motion back, and its joint states through forward kinematics the same poses."""
    _, exports, skill_id = service
    motion = exports.motion(skill_id, RATE)
    content = exports.export(skill_id, "mcap", RATE).file.content
    ((_, times, poses),) = decode_recording("reach.mcap", content, RecordingOptions(topic="/skill/pose"))
    np.testing.assert_allclose(times, motion.time, atol=1e-9)
    np.testing.assert_allclose(poses, motion.mean, atol=1e-12)
    options = RecordingOptions(topic="/skill/joint_states", forward_kinematics=("reach", "right"))
    ((_, _, reached),) = decode_recording("reach.mcap", content, options)
    assert np.linalg.norm(reached[:, :3] - motion.mean[:, :3], axis=1).max() < 1e-4  # the IK's 0.01 mm
