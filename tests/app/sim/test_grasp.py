"""The weld-based grasp of the pick-and-place scene (the hands have fixed fingers; a weld holds
the cube): attach only when the hand touches the cube, in the current relative pose, and release.
"""

from __future__ import annotations

from pathlib import Path

import mujoco
import numpy as np
import pytest

from app.sim.controller import TaskSpaceController, site_pose
from app.sim.grasp import GRASP_REACH, Grasp
from app.sim.scene import Scene, SceneError, resolve_scene
from vmp.exceptions import ConfigError

ROBOT = resolve_scene("pick_place").parent / "robot.xml"


def hand_at_the_cube() -> tuple[Scene, Grasp]:
    """The pick-and-place scene with the right hand's lower finger just above the cube's top."""
    scene = Scene.load("pick_place")
    grasp = Grasp.of(scene, "right")
    assert grasp is not None
    home = site_pose(scene, "right")
    controller = TaskSpaceController(scene, ("right",))
    target = np.array([0.399, -0.226, 0.849])  # the seeded pick-and-place skill's start
    for _ in range(200):
        controller.command({"right": (target, home[3:])})
        mujoco.mj_step(scene.model, scene.data, 5)
    return scene, grasp


def weld_residual(scene: Scene) -> np.ndarray:
    """(6,) violation of the active equality constraints (the weld): 3 positions [m], 3 angles."""
    mujoco.mj_forward(scene.model, scene.data)
    return scene.data.efc_pos[scene.data.efc_type == mujoco.mjtConstraint.mjCNSTR_EQUALITY]


def test_the_weld_holds_the_cube_in_the_pose_it_had_when_the_hand_touched_it() -> None:
    scene, grasp = hand_at_the_cube()
    assert 0.0 < grasp.gap() < GRASP_REACH and not grasp.holding
    cube, hand = grasp.held_body, grasp.hand
    assert grasp.attach() and grasp.holding
    residual = weld_residual(scene)
    assert residual.shape == (6,) and np.abs(residual).max() < 1e-6  # nothing jumps
    offset = scene.data.xpos[cube] - scene.data.xpos[hand]
    in_hand = scene.data.xmat[hand].reshape(3, 3).T @ offset  # (3,) the cube in the hand's frame
    controller = TaskSpaceController(scene, ("right",))
    pose = site_pose(scene, "right")
    for _ in range(100):  # lift the hand by 10 cm
        controller.command({"right": (pose[:3] + np.array([0.0, 0.0, 0.10]), pose[3:])})
        mujoco.mj_step(scene.model, scene.data, 5)
    lifted = scene.data.xmat[hand].reshape(3, 3).T @ (scene.data.xpos[cube] - scene.data.xpos[hand])
    assert scene.data.xpos[cube][2] > 0.775 + 0.08
    assert np.linalg.norm(lifted - in_hand) < 2e-3
    grasp.release()
    assert not grasp.holding and weld_residual(scene).size == 0
    for _ in range(100):
        mujoco.mj_step(scene.model, scene.data, 5)
    assert scene.data.xpos[cube][2] < 0.80  # let go, it fell back onto the table


def test_the_hand_away_from_the_cube_does_not_grasp() -> None:
    scene = Scene.load("pick_place")  # the hand at home, 11 cm from the cube
    grasp = Grasp.of(scene, "right")
    assert grasp is not None and grasp.gap() > 0.1
    assert not grasp.attach() and not grasp.holding


def test_only_a_scene_with_a_grasp_weld_on_the_arms_hand_has_a_grasp() -> None:
    assert Grasp.of(Scene.load("reach"), "right") is None
    assert Grasp.of(Scene.load("pick_place"), "left") is None  # the weld is on the right hand


def test_a_negative_reach_is_refused() -> None:
    with pytest.raises(ConfigError, match=r"grasp reach must be finite and >= 0, got -0.01"):
        Grasp(Scene.load("pick_place"), reach=-0.01)


def test_a_grasp_equality_that_is_not_a_weld_is_refused(tmp_path: Path) -> None:
    xml = tmp_path / "scene_connect.xml"
    xml.write_text(
        f"""<mujoco><include file="{ROBOT}"/>
  <worldbody><body name="cube" pos="0.4 -0.2 0.8"><freejoint/><geom type="box" size="0.02 0.02 0.02"/></body>
  </worldbody>
  <equality><connect name="grasp" body1="right_hand" body2="cube" anchor="0 0 0" active="false"/></equality>
</mujoco>"""
    )
    scene = Scene.load(xml, robot_toml=ROBOT.parent / "robot.toml")
    with pytest.raises(SceneError, match=r"'grasp' equality must be a body-based weld, it is a mjEQ_CONNECT"):
        Grasp.of(scene, "right")
