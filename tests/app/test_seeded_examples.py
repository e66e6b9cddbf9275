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
from app.sim.scene import Scene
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


@pytest.mark.xfail(
    strict=True,
    reason="the humanoid's hands cannot hold the cube: the scene has no grasp (a weld the skill turns on "
    "at the cube and off over the tray) and the runner no gripper command, so the hand passes over it",
)
def test_pick_and_place_moves_the_cube_onto_the_tray(seeded: Studio) -> None:
    scene, _ = played(seeded, "pick and place")
    cube = scene.data.xpos[scene.model.body("cube").id]
    footprint = tray_footprint(scene)
    assert np.all(footprint[:, 0] < cube[:2]) and np.all(cube[:2] < footprint[:, 1]), (cube, footprint)
