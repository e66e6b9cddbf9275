"""Each bundled example does what its name says when played in its scene (real MuJoCo, real IK)."""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path

import mujoco
import numpy as np
import pytest

from app.seed import seed_examples
from app.service import Studio
from app.sim.controller import execute
from app.sim.grasp import Grasp
from app.sim.runner import SkillRunner
from app.sim.scene import Scene, resolve_scene
from app.store import Store
from vmp.taskspace import TaskSpaceVMP


@pytest.fixture(scope="module")
def seeded(tmp_path_factory: pytest.TempPathFactory) -> Iterator[Studio]:
    """A store seeded with the examples (no live simulation, no training)."""
    store = Store(Path(tmp_path_factory.mktemp("seeded")) / "s.db")
    studio = Studio(store, simulate=False)
    seed_examples(studio, train=False)
    yield studio
    studio.close()
    store.close()


def played(studio: Studio, name: str) -> tuple[Scene, np.ndarray]:
    """The example skill ``name`` played in a fresh copy of its scene: the scene, the final hand pose."""
    skill = next(s for s in studio.skills.all() if s.name == name)
    model = studio.skills.model(skill.id)
    assert isinstance(model, TaskSpaceVMP)
    scene = Scene.load(skill.scene)
    return scene, execute(scene, model, arm=skill.arm).actual[-1]


def geom(scene: Scene, name: str) -> tuple[np.ndarray, np.ndarray]:
    """World position (3,) and MuJoCo size (3,) of a geom."""
    index = scene.model.geom(name).id
    return scene.data.geom_xpos[index].copy(), scene.model.geom_size[index].copy()


def gap_bounds(scene: Scene) -> np.ndarray:
    """(3, 2) [low, high] of the free space of the ladder's gap around its ``gap_center`` site.

    x: the ladder's depth (its rails' thickness); y: between the rails' inner faces; z: between
    the surfaces of the two rungs around the site.
    """
    (left, rail), (right, _) = geom(scene, "ladder_rail_left"), geom(scene, "ladder_rail_right")
    centre = scene.data.site_xpos[scene.model.site("gap_center").id]
    rungs = [geom(scene, f"ladder_rung_{k}") for k in range(4)]
    heights = [(float(position[2]), float(size[0])) for position, size in rungs]  # centre, radius
    below = max((z, r) for z, r in heights if z < centre[2])
    above = min((z, r) for z, r in heights if z > centre[2])
    return np.array(
        [
            [left[0] - rail[0], left[0] + rail[0]],
            [right[1] + rail[1], left[1] - rail[1]],
            [below[0] + below[1], above[0] - above[1]],
        ]
    )


def test_the_reach_ends_with_the_hand_in_the_ladders_gap_touching_nothing(seeded: Studio) -> None:
    scene, hand = played(seeded, "reach to the gap")
    bounds = gap_bounds(scene)
    assert np.all(bounds[:, 0] < hand[:3]) and np.all(hand[:3] < bounds[:, 1]), (hand[:3], bounds)
    ladder = scene.model.body("ladder").id
    touching = [
        (
            mujoco.mj_id2name(scene.model, mujoco.mjtObj.mjOBJ_GEOM, c.geom1),
            mujoco.mj_id2name(scene.model, mujoco.mjtObj.mjOBJ_GEOM, c.geom2),
        )
        for c in scene.data.contact[: scene.data.ncon]
        if ladder in (scene.model.geom_bodyid[c.geom1], scene.model.geom_bodyid[c.geom2])
    ]
    assert touching == []


def tray_footprint(scene: Scene) -> np.ndarray:
    """(2, 2) [low, high] of x and y inside the tray's walls (read from its geoms)."""
    bottom, size = geom(scene, "tray_bottom")
    walls = [i for i in range(scene.model.ngeom) if scene.model.geom_bodyid[i] == scene.model.body("tray").id]
    thickness = min(float(scene.model.geom_size[i][:2].min()) for i in walls)  # the walls' half-thickness
    return np.array(
        [[bottom[k] - size[k] + 2 * thickness, bottom[k] + size[k] - 2 * thickness] for k in (0, 1)]
    )


def pick_and_place(studio: Studio) -> tuple[TaskSpaceVMP, str]:
    """The seeded "pick and place" skill and its arm."""
    skill = next(s for s in studio.skills.all() if s.name == "pick and place")
    model = studio.skills.model(skill.id)
    assert isinstance(model, TaskSpaceVMP)
    return model, skill.arm


def carried(scene: Scene, skill: TaskSpaceVMP, arm: str) -> np.ndarray:
    """(n, 3) cube positions [m] after each control period of ``skill`` played by ``execute``."""
    cube = scene.model.body("cube").id
    path: list[np.ndarray] = []
    execute(scene, skill, arm=arm, observe=lambda s: path.append(s.data.xpos[cube].copy()))
    return np.array(path)


def cube_speed(scene: Scene) -> float:
    """Norm of the cube's (6,) velocity [m/s and rad/s]."""
    dof = scene.model.jnt_dofadr[scene.model.joint("cube_joint").id]
    return float(np.linalg.norm(scene.data.qvel[dof : dof + 6]))


def test_pick_and_place_moves_the_cube_over_the_obstacle_onto_the_tray(seeded: Studio) -> None:
    skill, arm = pick_and_place(seeded)
    scene = Scene.load("pick_place")
    path = carried(scene, skill, arm)
    footprint = tray_footprint(scene)
    assert np.all(footprint[:, 0] < path[-1, :2]) and np.all(path[-1, :2] < footprint[:, 1]), (
        path[-1],
        footprint,
    )
    obstacle, size = geom(scene, "obstacle_geom")
    half = float(scene.model.geom_size[scene.model.geom("cube_geom").id][2])
    top = obstacle[2] + size[2]
    assert path[:, 2].max() - half > top  # measured: its bottom 13.7 cm above the top
    over = np.abs(path[:, 1] - obstacle[1]) < size[1] + half  # the cube's y-range meets the obstacle's
    assert over.any() and np.all(path[over, 2] - half > top)  # measured: 4.6 cm clear at least
    assert cube_speed(scene) < 0.01  # measured 0.004 (m/s and rad/s): resting in the tray
    assert not scene.data.eq_active[scene.model.equality("grasp").id]  # let go at the goal


def test_the_studios_play_carries_the_cube_onto_the_tray_too(seeded: Studio) -> None:
    skill, arm = pick_and_place(seeded)
    scene = Scene.load("pick_place")
    runner = SkillRunner(scene, skill, arm=arm)
    for _ in range(200):  # idle: the hand moves to the skill's start, onto the cube
        runner.tick()
    runner.play()
    grasp = scene.model.equality("grasp").id
    assert scene.data.eq_active[grasp]
    cube, highest = scene.data.xpos[scene.model.body("cube").id], 0.0
    while runner.state == "playing":
        runner.tick()
        highest = max(highest, float(cube[2]))
    assert runner.state == "finished" and not scene.data.eq_active[grasp]
    for _ in range(50):
        runner.tick()
    footprint = tray_footprint(scene)
    assert np.all(footprint[:, 0] < cube[:2]) and np.all(cube[:2] < footprint[:, 1]), (cube, footprint)
    assert highest > 1.0  # measured 1.05 m: carried over the obstacle (top at 0.89 m)
    runner.reset()
    assert np.allclose(cube, scene.model.body("cube").pos) and not scene.data.eq_active[grasp]


def test_a_scene_without_the_grasp_weld_plays_as_before_leaving_the_cube(seeded: Studio) -> None:
    skill, arm = pick_and_place(seeded)
    scene = Scene.load("pick_place")
    spec = mujoco.MjSpec.from_file(str(resolve_scene("pick_place")))
    spec.delete(spec.equality("grasp"))
    model = spec.compile()
    bare = Scene(model, mujoco.MjData(model), scene.config, scene.arms, scene.home_key)
    bare.reset_home()
    start = bare.data.xpos[model.body("cube").id].copy()
    path = carried(bare, skill, arm)
    assert model.neq == 0 and Grasp.of(bare, arm) is None
    assert np.linalg.norm(path - start, axis=1).max() < 0.01  # the hand passes over it
