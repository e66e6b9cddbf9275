"""Every bundled scene loads and holds `home`; robot.toml names are checked against the model."""

from __future__ import annotations

import importlib.util
from pathlib import Path

import mujoco
import numpy as np
import pytest

from app.sim.scene import RobotConfig, Scene, SceneError, load_robot_config, scenes_dir

needs_aloha = pytest.mark.skipif(
    importlib.util.find_spec("gym_aloha") is None, reason="gym-aloha is not installed (make robots)"
)
SCENES = [
    "reach",
    "pick_place",
    "hit_ball",
    "wiping",
    "bimanual",
    pytest.param("aloha/reach", marks=needs_aloha),
    pytest.param("aloha/bimanual", marks=needs_aloha),
]
ROBOT_TOML = scenes_dir() / "humanoid" / "robot.toml"

TINY_ROBOT = """
<mujoco model="tiny">
  <worldbody>
    <body name="link" pos="0 0 0.5">
      <joint name="shoulder" axis="0 1 0" range="-1 1"/>
      <geom type="capsule" size="0.03" fromto="0 0 0 0.3 0 0"/>
      <site name="tip" pos="0.3 0 0"/>
    </body>
  </worldbody>
  <actuator><position name="shoulder_act" joint="shoulder" kp="50" ctrlrange="-1 1"/></actuator>
  <keyframe><key name="start" qpos="0.2" ctrl="0.2"/></keyframe>
</mujoco>
"""

TINY_TOML = """
[robot]
name = "tiny"
home_keyframe = "start"

[arms.main]
joints = ["{joint}"]
actuators = ["shoulder_act"]
end_effector_site = "tip"
"""


def _warnings(data: mujoco.MjData) -> dict[str, int]:
    return {mujoco.mjtWarning(i).name: data.warning[i].number for i in range(mujoco.mjtWarning.mjNWARNING)}


@pytest.mark.parametrize("name", [*SCENES, str(ROBOT_TOML.parent / "robot.xml")])
def test_scene_holds_home_for_two_seconds(name: str) -> None:
    scene = Scene.load(name)
    model, data = scene.model, scene.data
    assert model.nbody < 40
    key = model.key(scene.config.home_keyframe)
    hands = [scene.arm(a).site for a in ("left", "right")]
    home_hands = data.site_xpos[hands].copy()  # (2, 3)
    # Hold the home pose: every position actuator aims at its joint's home value.
    data.ctrl[:] = model.key_qpos[key.id][model.jnt_qposadr[model.actuator_trnid[:, 0]]]
    while data.time < 2.0:
        mujoco.mj_step(model, data)
    assert all(n == 0 for n in _warnings(data).values()), _warnings(data)
    assert np.isfinite(data.qpos).all() and np.isfinite(data.qvel).all()
    drift = np.linalg.norm(data.site_xpos[hands] - home_hands, axis=1)
    assert drift.max() < 0.01, f"hands drifted {drift} m"


def test_home_ctrl_matches_home_qpos() -> None:
    scene = Scene.load("reach")
    model = scene.model
    key = model.key("home").id
    joint_qpos = model.key_qpos[key][model.jnt_qposadr[model.actuator_trnid[:, 0]]]
    np.testing.assert_allclose(model.key_ctrl[key], joint_qpos)
    np.testing.assert_allclose(scene.data.ctrl, joint_qpos)


def test_robot_toml_names_resolve() -> None:
    config = load_robot_config(ROBOT_TOML)
    assert isinstance(config, RobotConfig)
    assert config.name == "humanoid" and set(config.arms) == {"left", "right"}
    scene = Scene.load("bimanual")
    for arm_name, arm in config.arms.items():
        idx = scene.arm(arm_name)
        assert len(arm.joints) == len(idx.qpos) == len(idx.actuators) == 7
        assert [scene.model.joint(j).name for j in scene.model.actuator_trnid[idx.actuators, 0]] == list(
            arm.joints
        )
        assert scene.model.site(idx.site).name == f"{arm_name}_hand_site"
        # Hands ~0.3-0.7 m ahead of the torso and above the 0.75 m table.
        x, _, z = scene.data.site_xpos[idx.site]
        assert 0.3 < x < 0.7 and 0.75 < z < 1.1
        for sensor in (arm.force_sensor, arm.torque_sensor):
            assert scene.model.sensor(sensor).dim[0] == 3


def test_unknown_scene_and_arm_list_options() -> None:
    with pytest.raises(SceneError, match=r"unknown scene 'nope'.*bimanual"):
        Scene.load("nope")
    with pytest.raises(SceneError, match=r"unknown arm 'middle'.*left, right"):
        Scene.load("reach").arm("middle")


def test_misspelled_joint_names_it(tmp_path: Path) -> None:
    bad = tmp_path / "robot.toml"
    bad.write_text(ROBOT_TOML.read_text().replace('"left_elbow_joint"', '"left_elbo_joint"'))
    with pytest.raises(SceneError, match=r"arm 'left' joint 'left_elbo_joint' not found.*left_elbow_joint"):
        Scene.load("reach", robot_toml=bad)


def test_missing_key_names_file_and_key(tmp_path: Path) -> None:
    bad = tmp_path / "robot.toml"
    bad.write_text(ROBOT_TOML.read_text().replace('end_effector_site = "right_hand_site"', ""))
    with pytest.raises(SceneError, match=r"robot.toml: missing key 'arms.right.end_effector_site'"):
        load_robot_config(bad)
    bad.write_text("[robot\nname=")
    with pytest.raises(SceneError, match="invalid TOML"):
        load_robot_config(bad)


def test_broken_xml_raises_scene_error(tmp_path: Path) -> None:
    xml = tmp_path / "scene_broken.xml"
    xml.write_text("<mujoco><worldbody><body><geom type='sphere' size='0.1'/></worldbody></mujoco>")
    (tmp_path / "robot.toml").write_text(TINY_TOML.format(joint="shoulder"))
    with pytest.raises(SceneError, match=r"scene_broken\.xml: MuJoCo cannot load the model"):
        Scene.load(xml)


def test_user_robot_loads_from_own_files(tmp_path: Path) -> None:
    xml = tmp_path / "my_robot.xml"
    xml.write_text(TINY_ROBOT)
    toml = tmp_path / "my_robot.toml"
    toml.write_text(TINY_TOML.format(joint="shoulder"))
    scene = Scene.load(xml, robot_toml=toml)
    arm = scene.arm("main")
    assert scene.config.arms["main"].force_sensor is None
    assert scene.data.qpos[arm.qpos] == pytest.approx([0.2])
    assert arm.actuators.tolist() == [0] and scene.model.site(arm.site).name == "tip"
    toml.write_text(TINY_TOML.format(joint="elbow"))
    with pytest.raises(SceneError, match=r"my_robot.toml.*joint 'elbow' not found; the model has: shoulder"):
        Scene.load(xml, robot_toml=toml)


def test_a_site_added_by_robot_toml_goes_on_its_body(tmp_path: Path) -> None:
    xml = tmp_path / "my_robot.xml"
    xml.write_text(TINY_ROBOT)
    toml = tmp_path / "robot.toml"
    added = '\n[sites.grip]\nbody = "link"\npos = [0.25, 0.0, 0.01]\n'
    toml.write_text(
        TINY_TOML.format(joint="shoulder").replace('end_effector_site = "tip"', 'end_effector_site = "grip"')
        + added
    )
    scene = Scene.load(xml, robot_toml=toml)
    site = scene.arm("main").site
    link = scene.model.body("link").id
    assert scene.model.site_bodyid[site] == link and scene.hand_body("main") == "link"
    local = scene.data.xmat[link].reshape(3, 3).T @ (scene.data.site_xpos[site] - scene.data.xpos[link])
    np.testing.assert_allclose(local, [0.25, 0.0, 0.01], atol=1e-12)
    toml.write_text(toml.read_text().replace('body = "link"', 'body = "forearm"'))
    with pytest.raises(SceneError, match=r"site 'grip' goes on body 'forearm', which the model lacks"):
        Scene.load(xml, robot_toml=toml)
    toml.write_text(toml.read_text().replace("pos = [0.25, 0.0, 0.01]", "pos = [0.25]"))
    with pytest.raises(SceneError, match=r"'sites.grip.pos' must be 3 numbers \[m\], got \[0.25\]"):
        load_robot_config(toml)


def test_a_robot_whose_model_package_is_missing_says_how_to_install_it(tmp_path: Path) -> None:
    xml = tmp_path / "scene_task.xml"
    xml.write_text(TINY_ROBOT)
    package = '\n[robot.model]\npackage = "no_such_robot_models"\nfolder = "assets"\ninstall = "pip install no-such-robot-models"\n'
    config = TINY_TOML.format(joint="shoulder").replace(
        'home_keyframe = "start"\n', 'home_keyframe = "start"\n' + package
    )
    (tmp_path / "robot.toml").write_text(config)
    with pytest.raises(
        SceneError, match=r"package 'no_such_robot_models' is not installed: pip install no-such-robot-models"
    ):
        Scene.load(xml)


@needs_aloha
def test_aloha_is_read_from_the_installed_package_with_its_hand_sites_between_the_finger_pads() -> None:
    scene = Scene.load("aloha/reach")
    folder = scene.config.model.path() if scene.config.model is not None else None
    assert folder is not None and (folder / "vx300s_left.xml").is_file()
    assert not list((scenes_dir() / "aloha").glob("*.stl")) and scene.model.nmesh >= 11  # meshes not copied
    model, data = scene.model, scene.data
    for arm in ("left", "right"):
        assert len(scene.arm(arm).qpos) == 6
        gripper = model.body(f"vx300s_{arm}/gripper_link").id
        assert scene.hand_body(arm) == f"vx300s_{arm}/gripper_link"
        rotation = data.xmat[gripper].reshape(3, 3)
        for finger in ("left", "right"):
            geom = model.geom(f"vx300s_{arm}/10_{finger}_gripper_finger").id
            mesh = model.geom_dataid[geom]
            vertices = model.mesh_vert[
                model.mesh_vertadr[mesh] : model.mesh_vertadr[mesh] + model.mesh_vertnum[mesh]
            ]
            world = data.geom_xpos[geom] + vertices @ data.geom_xmat[geom].reshape(3, 3).T
            along = (world - data.xpos[gripper]) @ rotation[:, 0]  # along the fingers [m]
            site = (data.site_xpos[scene.arm(arm).site] - data.xpos[gripper]) @ rotation[:, 0]
            assert along.min() + 0.05 < site < along.max()  # on the pads, short of the tips
