"""A scene's obstacles as covering spheres: every point of every obstacle geom lies inside one."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from app.errors import ConflictError
from app.sim.obstacles import obstacle_geoms, obstacle_spheres
from app.sim.scene import Scene
from app.studio.geoms import geom_mesh

SHAPES = """
<mujoco>
  <worldbody>
    <geom name="floor" type="plane" size="1 1 0.1"/>
    <geom name="obstacle_ball" type="sphere" size="0.05" pos="0.3 0 0.5"/>
    <geom name="obstacle_bar" type="capsule" size="0.02" fromto="0 -0.3 0.4 0.1 0.3 0.6"/>
    <geom name="obstacle_drum" type="cylinder" size="0.06 0.12" pos="-0.3 0 0.5" euler="0.4 0.2 0"/>
    <geom name="obstacle_egg" type="ellipsoid" size="0.03 0.05 0.08" pos="0 0.4 0.5"/>
    <body name="obstacle_shelf" pos="0.2 0.2 0.3" euler="0 0 0.7">
      <geom type="box" size="0.15 0.03 0.06"/>
    </body>
    <geom name="free_box" type="box" size="0.1 0.1 0.1" pos="1 1 1"/>
  </worldbody>
</mujoco>
"""


def test_every_point_of_every_obstacle_lies_inside_a_covering_sphere() -> None:
    model = mujoco.MjModel.from_xml_string(SHAPES)
    data = mujoco.MjData(model)
    geoms = obstacle_geoms(model)
    assert [model.geom(g).name for g in geoms] == [
        "obstacle_ball",
        "obstacle_bar",
        "obstacle_drum",
        "obstacle_egg",
        "",  # the shelf's box: its body is named obstacle_...
    ]
    spheres = obstacle_spheres(model, data)
    mujoco.mj_kinematics(model, data)
    for geom in geoms:
        mesh = geom_mesh(model, geom)
        surface = np.vstack([mesh.vertices, mesh.sample(2000, seed=0)])
        world = data.geom_xpos[geom] + surface @ data.geom_xmat[geom].reshape(3, 3).T
        assert np.all(spheres.gaps(world).min(axis=1) <= 1e-9), model.geom(geom).name
    free = data.geom_xpos[model.geom("free_box").id]
    assert spheres.gaps(free[None]).min() > 0.5  # what is not named an obstacle is not one
    assert len(spheres.radii) < 30  # a cover, not a point cloud


def test_the_pick_and_place_obstacle_is_two_spheres_around_its_box() -> None:
    scene = Scene.load("pick_place")
    spheres = obstacle_spheres(scene.model, scene.data)
    np.testing.assert_allclose(spheres.centres, [[0.42, -0.375, 0.785], [0.42, -0.375, 0.855]], atol=1e-12)
    np.testing.assert_allclose(spheres.radii, np.hypot(0.035, np.hypot(0.04, 0.04)))


def test_a_scene_without_obstacles_says_how_to_mark_them() -> None:
    scene = Scene.load("reach")
    with pytest.raises(ConflictError, match=r"name its obstacle geoms or bodies 'obstacle\.\.\.'"):
        obstacle_spheres(scene.model, scene.data)
