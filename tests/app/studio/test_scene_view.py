"""Geoms become meshes of the right size; SceneView draws real scenes in a real viser server and moves them."""

from __future__ import annotations

from collections.abc import Iterator

import mujoco
import numpy as np
import pytest
import viser

from app.sim.scene import Scene
from app.studio.geoms import (
    INFINITE_PLANE_HALF_EXTENT,
    geom_mesh,
    geom_rgba,
    geom_transform,
    visible_geoms,
)
from app.studio.scene_view import SceneView

# One geom of each kind. The meshes (a 0.2 x 0.1 x 0.05 box with a corner at the body origin, and
# a tetrahedron) are recentred and rotated into their inertial frames when MuJoCo compiles them.
SHAPES = """
<mujoco>
  <asset>
    <mesh name="brick" vertex="0 0 0  0.2 0 0  0 0.1 0  0.2 0.1 0  0 0 0.05  0.2 0 0.05  0 0.1 0.05  0.2 0.1 0.05"/>
    <mesh name="tetra" vertex="0 0 0  0.1 0 0  0 0.1 0  0 0 0.1"/>
    <hfield name="terrain" nrow="3" ncol="3" size="1 1 0.1 0.05"/>
    <material name="blue" rgba="0 0 1 1"/>
  </asset>
  <worldbody>
    <geom name="floor" type="plane" size="0 0 0.05"/>
    <geom name="mat" type="plane" size="1 2 0.05" material="blue"/>
    <geom name="terrain" type="hfield" hfield="terrain" pos="5 5 0"/>
    <body name="things" pos="1 2 3">
      <freejoint/>
      <geom name="box" type="box" size="0.1 0.2 0.3" rgba="1 0 0 1"/>
      <geom name="sphere" type="sphere" size="0.15" pos="1 0 0" rgba="1 0 0 1"/>
      <geom name="capsule" type="capsule" size="0.05 0.2" pos="2 0 0" rgba="0 1 0 0.5"/>
      <geom name="cylinder" type="cylinder" size="0.07 0.3" pos="3 0 0" rgba="0 1 0 0.5"/>
      <geom name="ellipsoid" type="ellipsoid" size="0.1 0.2 0.3" pos="4 0 0" rgba="0 1 0 0.5"/>
      <geom name="brick" type="mesh" mesh="brick" rgba="1 1 0 1"/>
      <geom name="tetra" type="mesh" mesh="tetra" pos="5 0 0" rgba="1 1 0 1"/>
      <geom name="hidden" type="box" size="0.1 0.1 0.1" rgba="1 1 1 0"/>
      <geom name="collision" type="box" size="0.1 0.1 0.1" group="3"/>
    </body>
    <body name="empty/name" pos="0 0 1">
      <joint type="slide"/>
      <geom type="sphere" size="0.1"/>
    </body>
  </worldbody>
</mujoco>
"""


@pytest.fixture(scope="module")
def shapes() -> mujoco.MjModel:
    return mujoco.MjModel.from_xml_string(SHAPES)


@pytest.fixture(scope="module")
def server() -> Iterator[viser.ViserServer]:
    srv = viser.ViserServer(host="127.0.0.1", port=0, verbose=False)
    yield srv
    srv.stop()


def _geom(model: mujoco.MjModel, name: str) -> int:
    return mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, name)


def _poses(data: mujoco.MjData) -> np.ndarray:
    return np.hstack([data.xpos, data.xquat])


def _names_under(server: viser.ViserServer, root: str) -> list[str]:
    # The server's registry of live nodes: what a late-joining client would be sent.
    return [n for n in server.scene._handle_from_node_name if n == root or n.startswith(root + "/")]


# --- geoms ------------------------------------------------------------------------------------


def test_box_extents_are_twice_the_size(shapes: mujoco.MjModel) -> None:
    mesh = geom_mesh(shapes, _geom(shapes, "box"))
    np.testing.assert_allclose(mesh.bounds, [[-0.1, -0.2, -0.3], [0.1, 0.2, 0.3]])


def test_sphere_and_ellipsoid_radii(shapes: mujoco.MjModel) -> None:
    sphere = geom_mesh(shapes, _geom(shapes, "sphere"))
    np.testing.assert_allclose(np.linalg.norm(sphere.vertices, axis=1), 0.15)
    ellipsoid = geom_mesh(shapes, _geom(shapes, "ellipsoid"))
    np.testing.assert_allclose(ellipsoid.bounds, [[-0.1, -0.2, -0.3], [0.1, 0.2, 0.3]], atol=1e-9)


def test_capsule_runs_along_z_and_is_centred(shapes: mujoco.MjModel) -> None:
    mesh = geom_mesh(shapes, _geom(shapes, "capsule"))
    half_length, radius = 0.2, 0.05
    np.testing.assert_allclose(mesh.bounds[:, 2], [-(half_length + radius), half_length + radius])
    np.testing.assert_allclose(mesh.bounds[:, :2], [[-radius, -radius], [radius, radius]], atol=1e-9)


def test_cylinder_runs_along_z(shapes: mujoco.MjModel) -> None:
    mesh = geom_mesh(shapes, _geom(shapes, "cylinder"))
    np.testing.assert_allclose(mesh.bounds, [[-0.07, -0.07, -0.3], [0.07, 0.07, 0.3]], atol=1e-9)


def test_plane_is_a_thin_box_with_its_top_at_zero(shapes: mujoco.MjModel) -> None:
    floor = geom_mesh(shapes, _geom(shapes, "floor"))
    h = INFINITE_PLANE_HALF_EXTENT
    np.testing.assert_allclose(floor.bounds[:, :2], [[-h, -h], [h, h]])
    assert floor.bounds[1, 2] == pytest.approx(0.0)
    assert 0 < -floor.bounds[0, 2] < 0.01
    mat = geom_mesh(shapes, _geom(shapes, "mat"))
    np.testing.assert_allclose(mat.bounds[:, :2], [[-1, -2], [1, 2]])


def test_mesh_geom_lands_where_the_mjcf_put_its_vertices(shapes: mujoco.MjModel) -> None:
    g = _geom(shapes, "brick")
    mesh = geom_mesh(shapes, g)
    assert len(mesh.vertices) == 8
    assert len(mesh.faces) == 12
    placed = mesh.copy().apply_transform(geom_transform(shapes, g))
    np.testing.assert_allclose(placed.bounds, [[0, 0, 0], [0.2, 0.1, 0.05]], atol=1e-9)
    # The second mesh's faces index its own vertices, not the model-wide array.
    g = _geom(shapes, "tetra")
    mesh = geom_mesh(shapes, g)
    assert (len(mesh.vertices), len(mesh.faces)) == (4, 4)
    placed = mesh.copy().apply_transform(geom_transform(shapes, g))
    np.testing.assert_allclose(placed.bounds, [[5, 0, 0], [5.1, 0.1, 0.1]], atol=1e-9)


def test_hfield_is_refused_by_name(shapes: mujoco.MjModel) -> None:
    with pytest.raises(ValueError, match="HFIELD"):
        geom_mesh(shapes, _geom(shapes, "terrain"))
    with pytest.raises(ValueError, match="out of range"):
        geom_mesh(shapes, shapes.ngeom)


def test_rgba_prefers_the_material(shapes: mujoco.MjModel) -> None:
    np.testing.assert_allclose(geom_rgba(shapes, _geom(shapes, "mat")), [0, 0, 1, 1])
    np.testing.assert_allclose(geom_rgba(shapes, _geom(shapes, "capsule")), [0, 1, 0, 0.5])
    reach = Scene.load("reach").model
    wood = reach.mat_rgba[mujoco.mj_name2id(reach, mujoco.mjtObj.mjOBJ_MATERIAL, "wood")]
    np.testing.assert_allclose(geom_rgba(reach, _geom(reach, "table_top")), wood)


def test_visible_geoms_skip_hidden_and_other_groups(shapes: mujoco.MjModel) -> None:
    visible = visible_geoms(shapes)
    assert _geom(shapes, "hidden") not in visible
    assert _geom(shapes, "collision") not in visible
    assert _geom(shapes, "collision") in visible_geoms(shapes, groups=(3,))


def test_reach_draws_the_visual_humanoid_and_the_scene_once() -> None:
    model = Scene.load("reach").model
    visible = visible_geoms(model)
    assert visible
    assert all(model.geom_group[g] != 3 for g in visible)
    assert all(model.geom_group[g] in (0, 2) for g in visible)
    for name in ("floor", "table_top", "ladder_rail_left", "ladder_rung_0", "rod_geom"):
        assert _geom(model, name) in visible
    assert _geom(model, "torso_col") not in visible
    # Every body of the robot and of the scene has something to draw.
    assert {int(model.geom_bodyid[g]) for g in visible} == set(range(model.nbody))


# --- SceneView --------------------------------------------------------------------------------


def _drive(scene: Scene, steps: int = 300) -> None:
    """Pushes every actuator towards the top of its range and steps the physics."""
    lo, hi = scene.model.actuator_ctrlrange.T
    scene.data.ctrl[:] = np.clip(scene.data.ctrl + 0.4, lo, hi)
    for _ in range(steps):
        mujoco.mj_step(scene.model, scene.data)


def _check_frames_follow(view: SceneView, data: mujoco.MjData) -> None:
    for body, handle in view.frames.items():
        np.testing.assert_allclose(handle.position, data.xpos[body], atol=1e-5)
        np.testing.assert_allclose(handle.wxyz, data.xquat[body], atol=1e-5)


@pytest.mark.parametrize("name", ["reach", "hit_ball"])
def test_scene_view_follows_the_simulation(server: viser.ViserServer, name: str) -> None:
    scene = Scene.load(name)
    model, data = scene.model, scene.data
    root = f"/test_{name}"
    view = SceneView(server.scene, model, root=root, atomic=server.atomic)
    try:
        drawn_bodies = {int(model.geom_bodyid[g]) for g in visible_geoms(model)} - {0}
        assert set(view.frames) == drawn_bodies
        assert view.n_frames == len(drawn_bodies)
        assert view.n_meshes >= view.n_frames
        assert all(h.name.startswith(root + "/") for h in view.frames.values())
        assert all(h.name.startswith(root + "/") for h in view.meshes)
        robot_node = f"{root}/{mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_BODY, 2)}"
        assert robot_node in _names_under(server, root)

        view.update(_poses(data))  # home keyframe, from the model's default pose
        _check_frames_follow(view, data)
        assert view.update(_poses(data)) == 0

        before = _poses(data)
        if name == "hit_ball":
            ball = model.body("ball").id
            data.qvel[model.jnt_dofadr[model.body_jntadr[ball]]] = 0.5  # roll it along +x
        _drive(scene)
        after = _poses(data)
        moved = {b for b in drawn_bodies if np.abs(after[b] - before[b]).max() > 1e-6}
        assert model.body("right_hand").id in moved
        assert model.body("base").id not in moved
        if name == "hit_ball":
            assert model.body("ball").id in moved

        assert view.update(after) == len(moved)
        _check_frames_follow(view, data)
        assert view.update(after.copy()) == 0
    finally:
        view.remove()


def test_remove_leaves_no_handles(server: viser.ViserServer) -> None:
    scene = Scene.load("reach")
    view = SceneView(server.scene, scene.model, root="/to_remove", atomic=server.atomic)
    meshes = view.meshes
    assert len(_names_under(server, "/to_remove")) == 1 + view.n_frames + view.n_meshes
    view.remove()
    assert _names_under(server, "/to_remove") == []
    assert view.n_frames == 0
    assert view.n_meshes == 0
    with pytest.raises(RuntimeError, match="removed"):
        meshes[0].color = (1, 2, 3)
    assert view.update(_poses(scene.data)) == 0


def test_scene_view_merges_by_colour_and_skips_what_it_cannot_draw(
    server: viser.ViserServer, shapes: mujoco.MjModel
) -> None:
    with pytest.warns(UserWarning, match="HFIELD"):
        view = SceneView(server.scene, shapes, root="/shapes")
    try:
        names = sorted(_names_under(server, "/shapes"))
        # World: floor (white) and mat (blue); body "things": red, green (half transparent),
        # yellow (both meshes); "empty/name" sanitized, grey.
        assert names == [
            "/shapes",
            "/shapes/empty_name",
            "/shapes/empty_name/mesh_0",
            "/shapes/things",
            "/shapes/things/mesh_0",
            "/shapes/things/mesh_1",
            "/shapes/things/mesh_2",
            "/shapes/world_0",
            "/shapes/world_1",
        ]
        opacities = sorted((m.opacity is None, m.opacity) for m in view.meshes)
        assert opacities[0] == (False, pytest.approx(0.5, abs=0.01))
        assert all(flag for flag, _ in opacities[1:])
        # The merged yellow mesh is brick + tetrahedron, in the body frame, faces re-indexed.
        yellow = next(m for m in view.meshes if m.name == "/shapes/things/mesh_2")
        assert (len(yellow.vertices), len(yellow.faces)) == (12, 16)
        assert yellow.faces.max() == 11
        assert yellow.faces[12:].min() == 8
        np.testing.assert_allclose(
            [yellow.vertices.min(axis=0), yellow.vertices.max(axis=0)],
            [[0, 0, 0], [5.1, 0.1, 0.1]],
            atol=1e-6,
        )
        # Initial poses are the model's default pose.
        np.testing.assert_allclose(view.frames[1].position, [1, 2, 3])
        with pytest.raises(ValueError, match="shape"):
            view.update(np.zeros((shapes.nbody + 1, 7)))
    finally:
        view.remove()
