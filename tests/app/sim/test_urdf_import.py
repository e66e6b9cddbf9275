"""`vmp-studio robot import`: a URDF becomes a studio robot that loads, is driven by IK and serves.

A 5-joint arm written by the test (a box mesh in PLY, which MuJoCo does not read, behind a
``package://`` path) runs everywhere; the Panda (one arm) and TALOS (a two-arm humanoid) of
``example-robot-data`` run where the ``robots`` extra is installed (CI installs it).
"""

from __future__ import annotations

import importlib.metadata
from pathlib import Path

import mujoco
import numpy as np
import pytest
import trimesh
from typer.testing import CliRunner

from app.cli import app
from app.sim.controller import site_pose
from app.sim.scene import Scene, SceneError
from app.sim.urdf_import import REACHED, TEST_REACH, find_arms, import_urdf

LINK = """
  <link name="link{k}">
    <inertial><mass value="{mass}"/><inertia ixx="0.002" iyy="0.002" izz="0.002" ixy="0" ixz="0" iyz="0"/></inertial>
    <visual><geometry><mesh filename="package://tiny_description/meshes/box.ply" scale="0.05 0.05 0.2"/></geometry></visual>
    <collision><origin xyz="0 0 0.1"/><geometry><cylinder radius="0.03" length="0.15"/></geometry></collision>
  </link>
  <joint name="joint{k}" type="revolute">
    <parent link="link{parent}"/><child link="link{k}"/>
    <origin xyz="0 0 {offset}"/><axis xyz="{axis}"/><limit lower="{lower}" upper="2.5" effort="50" velocity="2"/>
  </joint>"""


def tiny_urdf(root: Path) -> Path:
    """A 5-joint arm on a base, in ``root/tiny_description/urdf/tiny.urdf`` with a PLY box mesh
    (through ``package://tiny_description/``)."""
    package = root / "tiny_description"
    (package / "meshes").mkdir(parents=True)
    (package / "urdf").mkdir()
    trimesh.creation.box((1.0, 1.0, 1.0)).export(package / "meshes" / "box.ply")
    axes = ["0 0 1", "0 1 0", "0 1 0", "1 0 0", "0 1 0"]
    links = "".join(
        LINK.format(
            k=k,
            parent=k - 1,
            mass=1.0 - 0.15 * k,
            offset=0.05 if k == 1 else 0.2,
            axis=axes[k - 1],
            lower=0.5 if k == 3 else -2.5,  # the elbow's range excludes 0: home bends it (1.5 rad)
        )
        for k in range(1, 6)
    )
    urdf = package / "urdf" / "tiny.urdf"
    urdf.write_text(
        f"""<robot name="tiny">
  <link name="link0"><inertial><mass value="2"/><inertia ixx="0.01" iyy="0.01" izz="0.01" ixy="0" ixz="0" iyz="0"/></inertial></link>
  {links}
  <gazebo><plugin name="x" filename="libgazebo_ros_control.so"/></gazebo>
</robot>"""
    )
    return urdf


def test_a_urdf_becomes_a_robot_that_loads_reaches_and_holds_its_limits(tmp_path: Path) -> None:
    robot = import_urdf(tiny_urdf(tmp_path), tmp_path / "tiny")
    assert [(a.name, a.joints, a.tip) for a in robot.arms] == [
        ("arm", tuple(f"joint{k}" for k in range(1, 6)), "link5")
    ]
    assert robot.converted == 1 and (tmp_path / "tiny" / "meshes" / "000_box.stl").is_file()
    assert robot.reach_errors["arm"] < REACHED
    scene = Scene.load(robot.scene)  # every name of the proposed robot.toml exists in the model
    arm = scene.arm("arm")
    assert [scene.model.actuator(a).name for a in arm.actuators] == [f"arm_joint{k}" for k in range(1, 6)]
    assert scene.model.site(arm.site).name == "arm_hand_site"
    np.testing.assert_array_equal(
        scene.model.actuator_ctrlrange[arm.actuators],
        [[-2.5, 2.5], [-2.5, 2.5], [0.5, 2.5], [-2.5, 2.5], [-2.5, 2.5]],
    )
    assert scene.model.key("home").qpos[2] == pytest.approx(1.5)
    robot_bodies = [b for b in range(1, scene.model.nbody) if scene.model.body(b).name != "table"]
    assert (scene.model.body_gravcomp[robot_bodies] == 1.0).all()
    table = scene.model.body("table").id
    top = scene.data.xpos[table][2] + scene.model.geom_size[scene.model.geom("table_top").id][2]
    assert site_pose(scene, "arm")[2] - top > 0.1  # the hand clears the table at home
    mujoco.mj_step(scene.model, scene.data, 1000)  # 2 s holding home: the servos hold, nothing drifts
    home = scene.model.key("home").qpos
    assert np.abs(scene.data.qpos - home).max() < 1e-3


def test_the_import_command_reports_the_arms_and_the_reach(tmp_path: Path) -> None:
    result = CliRunner().invoke(
        app, ["robot", "import", str(tiny_urdf(tmp_path)), "--out", str(tmp_path / "r")]
    )
    assert result.exit_code == 0, result.output
    assert "arm arm: 5 joints to link5; test target reached" in result.output
    assert "1 meshes converted" in result.output
    bad = CliRunner().invoke(
        app,
        [
            "robot",
            "import",
            str(tmp_path / "tiny_description/urdf/tiny.urdf"),
            "--out",
            str(tmp_path / "b"),
            "--arm",
            "arm",
        ],
    )
    assert bad.exit_code == 2 and "--arm takes NAME=VALUE, got 'arm'" in bad.output


def test_bad_urdfs_get_errors_that_say_what_to_do(tmp_path: Path) -> None:
    urdf = tiny_urdf(tmp_path)
    moved = tmp_path / "elsewhere.urdf"
    moved.write_text(urdf.read_text())  # no parent folder named tiny_description any more
    with pytest.raises(
        SceneError, match=r"no folder named 'tiny_description'.*--package-dir tiny_description=FOLDER"
    ):
        import_urdf(moved, tmp_path / "a")
    robot = import_urdf(moved, tmp_path / "b", packages={"tiny_description": tmp_path / "tiny_description"})
    assert robot.reach_errors["arm"] < REACHED
    with pytest.raises(SceneError, match=r"arm 'left': no body named 'hand' in the model"):
        import_urdf(urdf, tmp_path / "c", tips={"left": "hand"})
    short = tmp_path / "short.urdf"
    short.write_text(urdf.read_text().replace('type="revolute"', 'type="fixed"', 3))
    with pytest.raises(SceneError, match=r"no arm found .* --arm NAME=LINK"):
        import_urdf(short, tmp_path / "d", packages={"tiny_description": tmp_path / "tiny_description"})
    html = tmp_path / "page.urdf"
    html.write_text("<html><body>not a robot</body></html>")
    with pytest.raises(SceneError, match=r"the root element is <html>, not <robot>"):
        import_urdf(html, tmp_path / "e")


def _example_robot(path: str) -> Path:
    try:
        files = importlib.metadata.files("example-robot-data") or []
    except importlib.metadata.PackageNotFoundError:
        pytest.skip("example-robot-data is not installed (pip install -e '.[robots]')")
    urdf = next((f for f in files if str(f).endswith(path)), None)
    assert urdf is not None, path
    return Path(str(urdf.locate()))


@pytest.mark.parametrize(
    ("path", "arms"),
    [
        ("robots/panda_description/urdf/panda.urdf", {"arm": 7}),
        ("robots/talos_data/robots/talos_reduced.urdf", {"left": 7, "right": 7}),
    ],
    ids=["panda", "talos"],
)
def test_example_robot_data_robots_import_with_their_arms(
    tmp_path: Path, path: str, arms: dict[str, int]
) -> None:
    robot = import_urdf(_example_robot(path), tmp_path / "robot")
    assert {a.name: len(a.joints) for a in robot.arms} == arms
    assert not robot.unreached, robot.reach_errors
    scene = Scene.load(robot.scene)
    for arm in arms:  # the check moved each hand by TEST_REACH, from the home posture
        assert np.linalg.norm(TEST_REACH) > 5 * REACHED
        assert (
            len(find_arms(scene.model, {arm: next(a.tip for a in robot.arms if a.name == arm)})[0].joints)
            == arms[arm]
        )
    print(
        f"{path}: {robot.seconds:.2f} s, {robot.converted} meshes converted, reach errors {dict(robot.reach_errors)}"
    )


def test_an_imported_robot_in_the_robots_folder_is_one_of_the_studios_scenes(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    from fastapi.testclient import TestClient

    from app.main import create_app
    from app.settings import Settings
    from app.sim.scene import ROBOTS_ENV, scene_catalogue

    robots = tmp_path / "robots"
    monkeypatch.setenv(ROBOTS_ENV, str(robots))
    result = CliRunner().invoke(app, ["robot", "import", str(tiny_urdf(tmp_path)), "--name", "Tiny Arm"])
    assert result.exit_code == 0, result.output
    assert (robots / "tiny_arm" / "scene_table.xml").is_file()
    assert "the studio lists it as scene tiny_arm/table" in result.output
    assert scene_catalogue()["tiny_arm"] == ("tiny_arm/table",)
    settings = Settings(
        db=tmp_path / "s.db", seed_examples=False, viser_port=None, realtime=False, scene="reach"
    )
    with TestClient(create_app(settings)) as client:
        listed = {r["name"]: r for r in client.get("/api/sim/robots").json()}
        assert listed["tiny_arm"]["arms"] == ["arm"] and listed["tiny_arm"]["missing"] is None
        loaded = client.post("/api/sim/scene", json={"scene": "tiny_arm/table"})
        assert loaded.status_code == 200 and loaded.json()["scene"] == "tiny_arm/table", loaded.text
