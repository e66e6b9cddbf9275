"""Joint space to task space: FK equals MuJoCo's own site pose, limits are checked, and both a
FK'd demonstration (task space) and the joint angles themselves (a position skill) fit skills."""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import mujoco
import numpy as np
import pytest

from app.io.recordings import JointLimitError, RecordingError, RecordingOptions, load_file
from app.io.recordings.kinematics import forward_kinematics
from app.service.events import Events
from app.service.skills import Skills
from app.sim.controller import site_pose
from app.sim.scene import Scene
from app.store import Store
from tests.app.io.writers import RosTopics, lerobot_episodes, ros_topics, write_lerobot, write_mcap

ARM = "right"


@pytest.fixture(scope="module")
def scene() -> Scene:
    return Scene.load("reach")


def arm_motion(scene: Scene, n: int = 60, reach: float = 1.0) -> np.ndarray:
    """(n, 7) joint positions [rad] from home to ``reach`` of the way to 80 % of each joint's range."""
    home = scene.data.qpos[scene.arm(ARM).qpos].copy()
    joints = [
        mujoco.mj_name2id(scene.model, mujoco.mjtObj.mjOBJ_JOINT, j) for j in scene.config.arms[ARM].joints
    ]
    low, high = scene.model.jnt_range[joints].T
    s = 0.5 - 0.5 * np.cos(np.linspace(0.0, np.pi, n))[:, None]  # (n, 1) from 0 to 1
    target = low + 0.8 * (high - low)
    return home + reach * s * (target - home)


def test_fk_equals_the_site_pose_mujoco_reports_after_mj_forward(scene: Scene) -> None:
    q = arm_motion(scene)
    poses = forward_kinematics(scene, ARM, q)
    assert poses.shape == (len(q), 7)
    reference = Scene.load("reach")
    for row, pose in zip(q[::7], poses[::7], strict=True):
        reference.data.qpos[reference.arm(ARM).qpos] = row
        mujoco.mj_forward(reference.model, reference.data)
        expected = site_pose(reference, ARM)
        np.testing.assert_allclose(pose[:3], expected[:3], rtol=0, atol=1e-12)
        assert abs(float(np.dot(pose[3:], expected[3:]))) == pytest.approx(1.0, abs=1e-12)  # same rotation
    assert np.all(np.sum(poses[1:, 3:] * poses[:-1, 3:], axis=1) > 0)  # continuous in sign
    np.testing.assert_array_equal(
        scene.data.qpos, Scene.load("reach").data.qpos
    )  # the scene's data untouched


def test_a_joint_out_of_its_range_and_a_wrong_width_are_named(scene: Scene) -> None:
    q = arm_motion(scene, 10)
    q[6, 3] = 2.75  # the elbow's range is [0, 2.5] rad
    with pytest.raises(
        JointLimitError,
        match=r"sample 6: joint 'right_elbow_joint' is at 2\.75 rad, outside its range \[0, 2\.5\] rad",
    ):
        forward_kinematics(scene, ARM, q, "episode_0002")
    with pytest.raises(
        RecordingError,
        match=r"arm 'right' needs 7 columns, one per joint \(right_shoulder_pitch_joint, .*right_wrist_yaw_joint\), got shape \(10, 3\)",
    ):
        forward_kinematics(scene, ARM, q[:, :3])


def arm_mcap(path: Path, scene: Scene, q: np.ndarray) -> tuple[Path, RosTopics]:
    """An MCAP file whose ``/joint_states`` carry the arm's joints, by their robot.toml names, at
    (n, 7) ``q`` (the other topics as :func:`ros_topics` makes them); the file and its topics."""
    topics = replace(ros_topics(n=len(q)), joints=q, joint_names=list(scene.config.arms[ARM].joints))
    return write_mcap(path, topics), topics


def test_joint_states_become_hand_poses_with_the_arms_joints_picked_by_name(
    tmp_path: Path, scene: Scene
) -> None:
    q = arm_motion(scene, 40)
    path, topics = arm_mcap(tmp_path / "arm.mcap", scene, q)
    ((name, t, poses),) = load_file(
        path, RecordingOptions.parse(topic="/joint_states", forward_kinematics="reach:right")
    )
    assert name == "arm /joint_states"
    np.testing.assert_array_equal(t, (topics.joint_stamps - topics.joint_stamps[0]) * 1e-9)
    np.testing.assert_array_equal(poses, forward_kinematics(scene, ARM, q))
    with pytest.raises(
        RecordingError, match=r"forward kinematics maps joint positions to poses; topic '/hand_pose' carries"
    ):
        load_file(path, RecordingOptions.parse(topic="/hand_pose", forward_kinematics="reach:right"))
    with pytest.raises(
        RecordingError,
        match=r"message 0 has no joint 'left_shoulder_pitch_joint'; its joints: right_shoulder_roll_joint",
    ):
        load_file(path, RecordingOptions.parse(topic="/joint_states", forward_kinematics="reach:left"))


def test_a_lerobot_state_of_joint_angles_becomes_hand_poses(tmp_path: Path, scene: Scene) -> None:
    episodes = lerobot_episodes([30, 25])
    episodes.states = [arm_motion(scene, n, reach).astype(np.float32) for n, reach in ((30, 0.5), (25, 1.0))]
    dataset = write_lerobot(tmp_path / "arm", episodes)
    demos = load_file(dataset, RecordingOptions.parse(forward_kinematics="reach:right"))
    for (_, t, poses), stamps, q in zip(demos, episodes.timestamps, episodes.states, strict=True):
        np.testing.assert_array_equal(t, stamps.astype(float))
        np.testing.assert_array_equal(poses, forward_kinematics(scene, ARM, q.astype(float)))
    with pytest.raises(
        RecordingError,
        match=r"demonstration 'episode_0000': forward kinematics of arm 'right' needs 7 columns",
    ):
        load_file(
            dataset,
            RecordingOptions.parse(columns=["observation.state[0:6]"], forward_kinematics="reach:right"),
        )


def skills(tmp_path: Path) -> tuple[Store, Skills]:
    store = Store(tmp_path / "s.db")
    return store, Skills(store, Events())


def test_an_fk_demonstration_fits_a_task_space_skill(tmp_path: Path, scene: Scene) -> None:
    q = arm_motion(scene, 80, reach=0.3)
    t = np.linspace(0.0, 2.0, len(q))
    poses = forward_kinematics(scene, ARM, q)
    store, service = skills(tmp_path)
    try:
        skill = service.create(
            "reach from joints", {"kind": "taskspace", "n_kernels": 10}, scene="reach", arm=ARM
        )
        service.add_demonstrations(skill.id, [("fk", t, poses)])
        fitted = service.fit(skill.id)
        assert fitted.fitted
        mean = service.mean(skill.id, np.array([1.0, 0.0]))  # (2, 7) at the start and the goal
        np.testing.assert_allclose(
            mean[0, :3], poses[0, :3], atol=2e-3
        )  # it starts and ends where the hand did
        np.testing.assert_allclose(mean[-1, :3], poses[-1, :3], atol=2e-3)
        joint_skill = service.create("joint angles", {"kind": "position", "n_dims": 7, "n_kernels": 10})
        service.add_demonstrations(joint_skill.id, [("angles", t, q)])  # a position skill holds j = 7 columns
        assert service.fit(joint_skill.id).fitted
    finally:
        store.close()


def test_joint_space_keeps_the_angles_of_the_arms_joints_and_checks_their_ranges(
    tmp_path: Path, scene: Scene
) -> None:
    q = arm_motion(scene, 40)
    path, _ = arm_mcap(tmp_path / "arm.mcap", scene, q)
    ((_, _, angles),) = load_file(
        path, RecordingOptions.parse(topic="/joint_states", joint_space="reach:right")
    )
    np.testing.assert_array_equal(angles, q)  # the arm's joints in robot.toml order, as recorded
    store, service = skills(tmp_path)
    try:  # a VMP over the 7 joint angles
        view = service.create("joints", {"kind": "position", "n_dims": q.shape[1]}, scene="reach", arm=ARM)
        service.add_demonstrations(view.id, [("joints", np.linspace(0.0, 2.0, 40), angles)])
        service.fit(view.id)
        np.testing.assert_allclose(service.mean(view.id, [1.0, 0.0]), q[[0, -1]], atol=2e-3)
    finally:
        store.close()

    beyond = arm_motion(scene, 40, reach=1.4)  # 0.8 + 0.4 * 0.8 of the range: past the upper limits
    arm_mcap(tmp_path / "beyond.mcap", scene, beyond)
    with pytest.raises(
        JointLimitError, match=r"demonstration 'beyond /joint_states', sample \d+: joint 'right_"
    ):
        load_file(
            tmp_path / "beyond.mcap", RecordingOptions.parse(topic="/joint_states", joint_space="reach:right")
        )
    with pytest.raises(
        RecordingError, match=r"a joint-space skill takes joint positions; topic '/hand_pose'"
    ):
        load_file(path, RecordingOptions.parse(topic="/hand_pose", joint_space="reach:right"))
    with pytest.raises(RecordingError, match=r"forward kinematics .* or joint space .*, not both"):
        RecordingOptions.parse(forward_kinematics="reach:right", joint_space="reach:right")
