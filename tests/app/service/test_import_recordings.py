"""``vmp-studio import-demos`` with recordings: a LeRobot dataset, an MCAP file and a rosbag2
directory into a real SQLite store, all or none, and help that says what each option takes."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

from app.cli import app
from app.service.events import Events
from app.service.skills import Skills
from app.sim.scene import Scene
from app.store import Store
from tests.app.io.writers import (
    RosTopics,
    lerobot_episodes,
    ros_topics,
    write_lerobot,
    write_mcap,
    write_rosbag2,
)

runner = CliRunner()


def new_skill(db: Path, config: dict[str, object], **place: str) -> int:
    store = Store(db)
    try:
        return Skills(store, Events()).create("skill", config, **place).id  # type: ignore[arg-type]
    finally:
        store.close()


def stored(db: Path, skill: int) -> list[tuple[str, np.ndarray, np.ndarray]]:
    store = Store(db)
    try:
        service = Skills(store, Events())
        demos = [service.demonstration(skill, view.id) for view in service.demonstrations(skill)]
        return [(d.summary.name, np.asarray(d.times), np.asarray(d.values)) for d in demos]
    finally:
        store.close()


def invoke(*args: str | Path) -> tuple[int, str]:
    result = runner.invoke(app, ["import-demos", *map(str, args)], env={"COLUMNS": "200", "NO_COLOR": "1"})
    return result.exit_code, result.output


def test_a_lerobot_dataset_with_columns_and_episodes(tmp_path: Path) -> None:
    db = tmp_path / "s.db"
    skill = new_skill(db, {"kind": "position", "n_dims": 3})
    episodes = lerobot_episodes([20, 25, 30, 22])
    dataset = write_lerobot(tmp_path / "pick_cube", episodes)
    code, output = invoke(
        skill,
        dataset,
        "--db",
        db,
        "--columns",
        "observation.state[x,y]",
        "--columns",
        "action[1]",
        "--episodes",
        "1-2",
    )
    assert code == 0, output
    assert "'episode_0001': 25 samples, 2.4 s" in output and "'episode_0002': 30 samples, 2.9 s" in output
    (name, t, y), second = stored(db, skill)
    assert (name, second[0]) == ("episode_0001", "episode_0002")
    np.testing.assert_array_equal(t, episodes.timestamps[1].astype(float))
    np.testing.assert_array_equal(
        y, np.column_stack([episodes.states[1][:, :2], episodes.actions[1][:, 1]]).astype(float)
    )


def test_all_or_none_a_bad_column_stores_nothing_and_lists_the_columns(tmp_path: Path) -> None:
    db = tmp_path / "s.db"
    skill = new_skill(db, {"kind": "position", "n_dims": 4})
    dataset = write_lerobot(tmp_path / "d", lerobot_episodes([10, 10]))
    code, output = invoke(skill, dataset, "--db", db, "--columns", "observation.effort")
    assert code == 2 and "its numeric columns: observation.state, action" in " ".join(output.split())
    code, output = invoke(skill, dataset, "--db", db, "--columns", "action")  # 2 columns for a 4-D skill
    assert code == 2 and "must have 4 columns for this skill" in " ".join(output.split())
    assert stored(db, skill) == []
    code, output = invoke(skill, dataset, "--db", db, "--topic", "/pose")
    assert code == 2 and "topic cannot be chosen for a LeRobot dataset" in " ".join(output.split())


def test_an_mcap_with_segments_and_joints(tmp_path: Path) -> None:
    db = tmp_path / "s.db"
    skill = new_skill(db, {"kind": "position", "n_dims": 2})
    topics = ros_topics(n=40)
    path = write_mcap(tmp_path / "pick.mcap", topics)
    args = [
        "--topic",
        "/joint_states",
        "--joints",
        "wrist,shoulder",
        "--segment",
        "0:0.5",
        "--segment",
        "1:1.5",
    ]
    code, output = invoke(skill, path, "--db", db, *args)
    assert code == 0, output
    first, second = stored(db, skill)
    assert (first[0], second[0]) == ("pick /joint_states 0-0.5 s", "pick /joint_states 1-1.5 s")
    # joint states are logged 25 ms after each 50 ms tick: 0-0.5 s holds 0 to 9, 1-1.5 s holds 20 to 29
    np.testing.assert_array_equal(first[2], topics.joints[0:10][:, [2, 0]])
    np.testing.assert_array_equal(second[2], topics.joints[20:30][:, [2, 0]])
    code, output = invoke(skill, path, "--db", db, "--topic", "/joint_states", "--joints", "wrist,knee")
    assert code == 2 and "has no joint 'knee'; its joints: elbow, wrist, shoulder" in " ".join(output.split())
    assert len(stored(db, skill)) == 2


@pytest.mark.parametrize("storage", ["sqlite3", "mcap"])
def test_a_rosbag2_directory_of_poses_into_a_task_space_skill(tmp_path: Path, storage: str) -> None:
    db = tmp_path / "s.db"
    skill = new_skill(db, {"kind": "taskspace"}, scene="reach", arm="right")
    topics = ros_topics(n=40)
    bag = write_rosbag2(tmp_path / "pick", topics, storage)
    code, output = invoke(skill, bag, "--db", db, "--topic", "/hand_pose", "--time-base", "log")
    assert code == 0, output
    ((name, t, y),) = stored(db, skill)
    assert name == "pick /hand_pose"
    np.testing.assert_array_equal(t, (topics.pose_log - topics.pose_log[0]) * 1e-9)
    np.testing.assert_array_equal(y[:, :3], topics.poses[:, :3])


def test_joint_states_through_forward_kinematics(tmp_path: Path) -> None:
    db = tmp_path / "s.db"
    skill = new_skill(db, {"kind": "taskspace"}, scene="reach", arm="right")
    scene = Scene.load("reach")
    home = scene.data.qpos[scene.arm("right").qpos]
    base = ros_topics(n=30)
    q = home + np.linspace(0.0, 0.3, 30)[:, None] * np.array([1.0, 0.5, 0.2, 0.5, 0.1, 0.2, 0.1])
    names = list(scene.config.arms["right"].joints)
    path = write_mcap(
        tmp_path / "arm.mcap",
        RosTopics(base.pose_log, base.pose_stamps, base.poses, base.joint_log, base.joint_stamps, q, names),
    )
    code, output = invoke(
        skill, path, "--db", db, "--topic", "/joint_states", "--forward-kinematics", "reach:right"
    )
    assert code == 0, output
    ((_, _, y),) = stored(db, skill)
    assert y.shape == (30, 7)
    code, output = invoke(
        skill, path, "--db", db, "--topic", "/joint_states", "--forward-kinematics", "reach:middle"
    )
    assert code == 2 and "unknown arm 'middle'; the robot has: left, right" in " ".join(output.split())


def test_the_help_says_what_each_option_takes() -> None:
    result = runner.invoke(app, ["import-demos", "--help"], env={"COLUMNS": "200", "NO_COLOR": "1"})
    text = " ".join(result.output.split())
    for expected in (
        "--columns",
        "observation.state[x,y,z]",
        "--episodes",
        "0,3,5-9",
        "--time-base",
        "frame_index / fps",
        "header",
        "--topic",
        "PoseStamped or JointState",
        "--segment",
        "START:END",
        "--joints",
        "--forward-kinematics",
        "SCENE:ARM",
        "rosbag2",
        ".mcap",
        "LeRobot v3 dataset",
    ):
        assert expected in text, expected
