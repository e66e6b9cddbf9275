"""Task-space control in the reach scene: pose steps of one and both hands, and a played VMP skill.

Measured (MuJoCo 4.0.1, mink 1.3, default gains): the right-hand step of 9.8 cm and 12.8 degrees
is within 5 mm / 3 degrees after 0.23 s and ends 0.03 mm / 0.01 degrees off after 2 s; both hands
together are within tolerance after 0.22 s (0.02 mm off after 2 s); the 1 s skill ends 0.04 mm
from its goal, its tracking error peaks at 16.5 mm (servo lag) mid-motion.
"""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from app.sim.controller import TaskSpaceController, execute, site_pose
from app.sim.scene import Scene
from vmp import quaternion as quat
from vmp.elementary import minimum_jerk
from vmp.exceptions import QuaternionError
from vmp.taskspace import TaskSpaceVMP

POSITION_TOL = 5e-3  # [m]
ANGLE_TOL = np.deg2rad(3.0)  # [rad]


@pytest.fixture
def scene() -> Scene:
    return Scene.load("table")  # free space in front of the hands


def offset_pose(pose: np.ndarray, shift: list[float], rotvec: list[float]) -> np.ndarray:
    """(7,) ``pose`` moved by ``shift`` [m] and rotated by the world-frame ``rotvec`` [rad]."""
    return np.concatenate([pose[:3] + shift, quat.multiply(quat.exp(rotvec), pose[3:])])


def drive(scene: Scene, controller: TaskSpaceController, goals: dict[str, np.ndarray]) -> float | None:
    """Holds ``goals`` for 2 s at 100 Hz; returns the first time [s] all hands were within tolerance."""
    reached = None
    for k in range(200):
        controller.command({arm: (goal[:3], goal[3:]) for arm, goal in goals.items()})
        mujoco.mj_step(scene.model, scene.data, 5)
        poses = {arm: site_pose(scene, arm) for arm in goals}
        ok = all(
            np.linalg.norm(poses[arm][:3] - goal[:3]) < POSITION_TOL
            and quat.geodesic_distance(poses[arm][3:], goal[3:]) < ANGLE_TOL
            for arm, goal in goals.items()
        )
        if ok and reached is None:
            reached = (k + 1) * 0.01
    return reached


def assert_at(scene: Scene, arm: str, goal: np.ndarray, position_tol: float = POSITION_TOL) -> None:
    pose = site_pose(scene, arm)
    assert np.linalg.norm(pose[:3] - goal[:3]) < position_tol
    assert quat.geodesic_distance(pose[3:], goal[3:]) < ANGLE_TOL


def test_right_hand_reaches_pose_10cm_away(scene: Scene) -> None:
    goal = offset_pose(site_pose(scene, "right"), [0.06, 0.05, -0.06], [0.0, 0.2, 0.1])
    controller = TaskSpaceController(scene, ("right",))
    reached = drive(scene, controller, {"right": goal})
    assert reached is not None and reached <= 0.5  # measured 0.23 s
    assert_at(scene, "right", goal)  # measured 0.03 mm, 0.01 degrees after 2 s
    home = scene.model.key_qpos[scene.home_key]
    left = scene.arm("left").qpos
    np.testing.assert_allclose(scene.data.qpos[left], home[left], atol=1e-6)  # untouched arm holds
    assert not scene.data.warning.number.any()


def test_both_arms_reach_their_targets(scene: Scene) -> None:
    goals = {
        "right": offset_pose(site_pose(scene, "right"), [0.05, 0.05, -0.05], [0.0, 0.2, 0.0]),
        "left": offset_pose(site_pose(scene, "left"), [0.05, -0.05, -0.05], [0.0, 0.2, 0.0]),
    }
    controller = TaskSpaceController(scene, ("left", "right"))
    reached = drive(scene, controller, goals)
    assert reached is not None and reached <= 0.5  # measured 0.22 s
    for arm, goal in goals.items():
        assert_at(scene, arm, goal)


def reaching_skill(home: np.ndarray, goal: np.ndarray, seed: int = 0) -> TaskSpaceVMP:
    """TaskSpaceVMP fitted to 4 min-jerk demos home -> goal (1 s) with seeded 1 cm mid-way bumps."""
    rng = np.random.default_rng(seed)
    t = np.linspace(0.0, 1.0, 101)
    progress = minimum_jerk(t)
    orientations = quat.slerp(home[3:], goal[3:], progress)
    demos = []
    for _ in range(4):
        bump = np.sin(np.pi * t)[:, None] * rng.normal(0.0, 0.01, 3)
        positions = home[:3] + progress[:, None] * (goal[:3] - home[:3]) + bump
        demos.append((t, np.hstack([positions, orientations])))
    return TaskSpaceVMP(n_kernels=10).fit(demos)


def test_skill_played_to_the_end_reaches_its_goal(scene: Scene) -> None:
    # 15 cm forward and 10 cm lower is out of reach (0.78 m from the shoulder, arm 0.755 m):
    # the goal is 10 cm forward, 10 cm lower with the fingers pitched 0.3 rad down.
    home = site_pose(scene, "right")
    goal = offset_pose(home, [0.10, 0.0, -0.10], [0.0, 0.3, 0.0])
    skill = reaching_skill(home, goal)
    np.testing.assert_allclose(skill.mean([0.0])[0], goal, atol=1e-6)
    run = execute(scene, skill, "right")
    assert run.times[-1] == pytest.approx(skill.duration + 0.5)
    assert np.linalg.norm(run.actual[-1, :3] - goal[:3]) < 0.01  # measured 0.04 mm
    assert quat.geodesic_distance(run.actual[-1, 3:], goal[3:]) < ANGLE_TOL
    assert run.position_error.max() < 0.025  # measured 16.5 mm at t = 0.7 s
    assert not scene.data.warning.number.any()


@pytest.mark.parametrize("rotvec", [[0.0, 0.0, 0.0], [0.3, -0.2, 0.1], [0.0, 0.0, 3.1]])
def test_feed_forward_target_is_the_world_frame_rotation_of_the_pose(
    scene: Scene, rotvec: list[float]
) -> None:
    controller = TaskSpaceController(scene, ("right",), ik_dt=0.01)
    pose = site_pose(scene, "right")
    twist = np.concatenate([[0.1, -0.2, 0.3], np.asarray(rotvec) / 0.01])
    controller.command({"right": (pose[:3], pose[3:])}, {"right": twist})
    target = controller.ik.frame_tasks["right"].transform_target_to_world
    expected = offset_pose(pose, [0.001, -0.002, 0.003], rotvec)
    np.testing.assert_allclose(target.translation(), expected[:3], atol=1e-12)
    assert quat.geodesic_distance(target.rotation().wxyz, expected[3:]) < 1e-9


def test_zero_target_quaternion_is_refused_with_the_arm_named(scene: Scene) -> None:
    controller = TaskSpaceController(scene, ("right",))
    with pytest.raises(QuaternionError, match="arm 'right' is a zero quaternion"):
        controller.command({"right": (site_pose(scene, "right")[:3], np.zeros(4))})


def test_a_held_pose_is_commanded_without_solving_until_the_arm_moves(scene: Scene) -> None:
    controller = TaskSpaceController(scene, ("right",))
    home = site_pose(scene, "right")  # held at home, as the idle runner holds it: the joints rest
    drive(scene, controller, {"right": home})
    solves = controller.solves
    held = []
    for _ in range(50):
        held.append(controller.command({"right": (home[:3], home[3:])}))
        mujoco.mj_step(scene.model, scene.data, 5)
    assert controller.solves == solves
    np.testing.assert_array_equal(scene.data.ctrl[scene.arm("right").actuators], held[-1])
    fresh = TaskSpaceController(scene, ("right",)).command({"right": (home[:3], home[3:])})
    np.testing.assert_allclose(held[-1], fresh, atol=1e-9)  # the command a solve gives now
    assert_at(scene, "right", home, position_tol=1e-4)

    joint = scene.arm("right").qpos[0]
    scene.data.qpos[joint] += 0.01  # a push moves a joint by 0.01 rad
    mujoco.mj_forward(scene.model, scene.data)
    pushed = controller.command({"right": (home[:3], home[3:])})
    assert controller.solves == solves + 1
    assert abs(pushed[0] - held[-1][0]) < 1e-4  # solved from the pushed joints: it pulls them back
    moved = offset_pose(home, [0.0, 0.01, 0.0], [0.0, 0.0, 0.0])
    controller.command({"right": (moved[:3], moved[3:])})  # a new target: solved again
    assert controller.solves == solves + 2


def test_a_pose_held_away_from_home_solves_rarely_and_stays_on_target(scene: Scene) -> None:
    controller = TaskSpaceController(scene, ("right",))
    goal = offset_pose(site_pose(scene, "right"), [0.05, 0.0, -0.05], [0.0, 0.2, 0.0])
    drive(scene, controller, {"right": goal})  # the posture task still creeps in the null space
    solves = controller.solves
    for _ in range(200):
        controller.command({"right": (goal[:3], goal[3:])})
        mujoco.mj_step(scene.model, scene.data, 5)
    assert 1 <= controller.solves - solves <= 20  # the creep solves again now and then, not each tick
    assert_at(scene, "right", goal, position_tol=1e-4)
