"""In MuJoCo: the humanoid's right hand reaches around an obstacle no demonstration went round.

Five demonstrations (minimum-jerk, 1.5 s, 1 cm seeded bumps mid-way, the orientation held) move
the hand 20 cm to its left; a task-space VMP is fitted on them. Then a sphere of radius 3 cm is
put on the demonstrated line, half-way (the ``table`` scene plus one body, compiled with
``MjSpec``). The skill is played by the studio's :class:`~app.sim.runner.SkillRunner` (mink IK,
the arm's position servos) once as demonstrated and once after
:func:`vmp.planner.place_via_points` placed via-points on its position with ``margin``. Measured
per run: control ticks with a contact between the robot and the obstacle, the hand site's
smallest distance from the obstacle's surface, and how far from the goal the hand ends 0.5 s
after the motion.

Measured (seed 0): as demonstrated the hand hits the obstacle (132 ticks in contact) and ends
9.7 cm short of the goal; planned with margin 6 cm (3 via-points) it keeps 6.9 cm from the
obstacle, never touches it and ends 0.6 mm from the goal. The planner keeps the hand *site*
clear, and the hand's collision geoms reach about 5 cm from it: with a 4 cm margin the site
kept 5.6 cm, but the fingers touched the obstacle in 48 ticks.
"""

from __future__ import annotations

import copy
import dataclasses
from dataclasses import dataclass

import mujoco
import numpy as np

from app.sim.controller import site_pose
from app.sim.loop import SimulationLoop
from app.sim.runner import SkillRunner
from app.sim.scene import Scene, resolve_scene
from vmp.elementary import minimum_jerk
from vmp.planner import Spheres, place_via_points
from vmp.taskspace import TaskSpaceVMP

#: The reach: hand displacement [m] (world frame), duration [s], obstacle radius [m].
SHIFT, DURATION, RADIUS = (0.0, 0.20, 0.0), 1.5, 0.03
ARM, SCENE, OBSTACLE = "right", "table", "obstacle_unseen"


@dataclass(frozen=True)
class ReachOutcome:
    """One played reach.

    Attributes:
        contact_ticks: Control ticks with a contact between the robot and the obstacle.
        clearance: Smallest distance [m] of the hand site from the obstacle's surface (< 0: inside).
        goal_error: Distance [m] of the hand site from the goal 0.5 s after the motion.
        via_points: Via-points the planner placed (0 as demonstrated).
    """

    contact_ticks: int
    clearance: float
    goal_error: float
    via_points: int


def demonstrated_reach(scene: Scene, seed: int) -> tuple[TaskSpaceVMP, np.ndarray]:
    """The fitted skill and its (7,) goal pose, from the right hand's home pose."""
    rng = np.random.default_rng(seed)
    home = site_pose(scene, ARM)
    goal = np.concatenate([home[:3] + SHIFT, home[3:]])
    t = np.linspace(0.0, DURATION, 151)
    progress = minimum_jerk(t / DURATION)[:, None]
    demos = []
    for _ in range(5):
        bump = np.sin(np.pi * t / DURATION)[:, None] * rng.normal(0.0, 0.01, 3)
        positions = home[:3] + progress * (goal[:3] - home[:3]) + bump
        demos.append((t, np.hstack([positions, np.tile(home[3:], (len(t), 1))])))
    return TaskSpaceVMP(n_kernels=10).fit(demos), goal


def with_obstacle(scene: Scene, centre: np.ndarray, radius: float) -> Scene:
    """``scene`` plus a static sphere named :data:`OBSTACLE` (appended: every index of the robot stays)."""
    spec = mujoco.MjSpec.from_file(str(resolve_scene(SCENE)))
    body = spec.worldbody.add_body(name=OBSTACLE, pos=[float(v) for v in centre])
    body.add_geom(
        name=OBSTACLE, type=mujoco.mjtGeom.mjGEOM_SPHERE, size=[radius, 0.0, 0.0], rgba=[0.9, 0.6, 0.1, 1]
    )
    model = spec.compile()
    assert (model.nq, model.nu, model.nsite) == (scene.model.nq, scene.model.nu, scene.model.nsite)
    blocked = dataclasses.replace(scene, model=model, data=mujoco.MjData(model))
    blocked.reset_home()
    return blocked


def play(
    scene: Scene, skill: TaskSpaceVMP, centre: np.ndarray, goal: np.ndarray, placed: int
) -> ReachOutcome:
    """Play ``skill`` from home to its end plus 0.5 s and measure it against the obstacle."""
    scene.reset_home()
    obstacle = mujoco.mj_name2id(scene.model, mujoco.mjtObj.mjOBJ_GEOM, OBSTACLE)
    runner = SkillRunner(scene, skill, arm=ARM)
    loop = SimulationLoop(runner, realtime=False)
    runner.play()
    ticks, clearance = 0, np.inf
    for _ in range(round((skill.duration + 0.5) / runner.control_dt)):
        loop.run_for(runner.control_dt)
        data = scene.data
        ticks += any(obstacle in (c.geom1, c.geom2) for c in data.contact[: data.ncon])
        clearance = min(clearance, float(np.linalg.norm(site_pose(scene, ARM)[:3] - centre)) - RADIUS)
    goal_error = float(np.linalg.norm(site_pose(scene, ARM)[:3] - goal[:3]))
    return ReachOutcome(ticks, clearance, goal_error, placed)


def reach_around(seed: int, margin: float) -> dict[str, ReachOutcome]:
    """The reach as demonstrated ("demonstrated") and with the planner's via-points ("planned")."""
    base = Scene.load(SCENE)
    skill, goal = demonstrated_reach(base, seed)
    centre = skill.position.mean(np.array([0.5]))[0]  # on the demonstrated line, half-way
    scene = with_obstacle(base, centre, RADIUS)
    planned = copy.deepcopy(skill)
    plan = place_via_points(planned.position, Spheres(centre[None], np.array([RADIUS])), margin)
    return {
        "demonstrated": play(scene, skill, centre, goal, 0),
        "planned": play(scene, planned, centre, goal, len(plan.via_points)),
    }
