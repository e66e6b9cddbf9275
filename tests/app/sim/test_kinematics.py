"""Joint trajectories of the bundled reach skill: IK within the limits, replayed in MuJoCo.

Measured (MuJoCo 4.0.1, mink 1.3; 258 poses of the 2.57 s reach to the gap at 100 Hz): forward
kinematics of the solution is at most 0.010 mm and 0.001 degrees off its targets (0.004 degrees
with the hand turning by 28.6 degrees on the way), and setting qpos in MuJoCo gives the same
poses to 1e-12. Tracked by the right arm's position servos
(``ctrl`` = the next sample, stepped at the exported rate from the first sample's posture at
rest) the hand lags by at most 18.2 mm (19.3 mm turning; mid-motion: the servos' lag, as in the
live controller) and ends within 1 mm of the goal after 0.5 s of hold. A stretch moved 60 cm
out of reach is reported by its first and last phase, worst 48 cm off."""

from __future__ import annotations

import importlib.util

import mujoco
import numpy as np
import pytest

from app.seed import EXAMPLES
from app.sim.controller import site_pose
from app.sim.kinematics import forward_kinematics, joint_limits, manipulability, solve_joint_trajectory
from app.sim.scene import Scene
from app.skills import SkillConfig, fit_model
from vmp import quaternion as quat
from vmp.phase import LinearPhase
from vmp.taskspace import PoseViaPoint, TaskSpaceVMP

RATE = 100.0  # [Hz]
#: Largest lag [m] of the servo-tracked hand behind the exported poses (measured 18.2 and 19.3 mm).
SERVO_LAG = 0.025


@pytest.fixture(scope="module")
def scene() -> Scene:
    return Scene.load("reach")


@pytest.fixture(scope="module", params=["bundled", "turning"])
def reach(request: pytest.FixtureRequest) -> TaskSpaceVMP:
    """The bundled "reach to the gap" skill, fitted as the seeded example is ("bundled": its hand
    keeps its orientation) or with a via-point at phase 0.5 turning the hand 0.5 rad (28.6
    degrees) about the world's z axis ("turning")."""
    with np.load(EXAMPLES) as data:
        demos = list(zip(data["reach_times"], data["reach_poses"], strict=True))
    model = fit_model(SkillConfig(kind="taskspace", n_kernels=20), demos)
    assert isinstance(model, TaskSpaceVMP)
    if request.param == "turning":
        upright = model.mean([0.5])[0, 3:]
        model.add_via_point(PoseViaPoint(0.5, orientation=quat.multiply(quat.exp([0.0, 0.0, 0.5]), upright)))
    return model


def grid(model: TaskSpaceVMP) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Times [s], phases and poses of ``model`` at :data:`RATE` (the duration appended)."""
    times = np.append(np.arange(0.0, model.duration, 1.0 / RATE), model.duration)
    phases = LinearPhase(model.duration).phase(times)
    return times, phases, model.mean(phases)


def errors(poses: np.ndarray, targets: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(n,) position [m] and orientation [rad] errors."""
    return (
        np.linalg.norm(poses[:, :3] - targets[:, :3], axis=1),
        quat.geodesic_distance(poses[:, 3:], targets[:, 3:]),
    )


def test_the_reach_is_solved_within_tolerance_inside_the_joint_limits(scene, reach) -> None:
    times, phases, targets = grid(reach)
    joints = solve_joint_trajectory(scene, "right", targets, times, phases)
    report = joints.report
    print(f"\n{len(times)} poses: {report.summary()}")
    assert report.within_tolerance and report.out_of_reach == ()
    assert report.worst_position_error < 1e-4 and report.worst_orientation_error < 1e-3  # 0.01 mm, 0.001 deg
    position, angle = errors(joints.poses, targets)
    assert report.worst_position_error == position.max()
    assert report.worst_position_phase == phases[np.argmax(position)]
    assert report.worst_orientation_phase == phases[np.argmax(angle)]
    limits = joint_limits(scene, "right")
    np.testing.assert_array_equal(joints.limits, limits)
    assert np.all(joints.positions >= limits[:, 0]) and np.all(joints.positions <= limits[:, 1])
    assert joints.joint_names == scene.config.arms["right"].joints
    np.testing.assert_allclose(joints.velocities, np.gradient(joints.positions, times, axis=0))
    assert np.abs(np.diff(joints.positions, axis=0)).max() < 0.05  # warm started: no jump [rad]


def test_setting_the_joints_in_mujoco_reproduces_the_motion(scene, reach) -> None:
    times, phases, targets = grid(reach)
    joints = solve_joint_trajectory(scene, "right", targets, times, phases)
    model, data = scene.model, mujoco.MjData(scene.model)
    mujoco.mj_resetDataKeyframe(model, data, scene.home_key)
    arm = scene.arm("right")
    replayed = np.empty_like(targets)
    for pose, q in zip(replayed, joints.positions, strict=True):
        data.qpos[arm.qpos] = q
        mujoco.mj_kinematics(model, data)
        pose[:3] = data.site_xpos[arm.site]
        mujoco.mju_mat2Quat(pose[3:], data.site_xmat[arm.site])
    position, angle = errors(replayed, targets)
    print(f"\nreplayed by qpos: worst {position.max() * 1e3:.4f} mm, {np.rad2deg(angle.max()):.4f} deg")
    assert position.max() < 1e-4 and angle.max() < 1e-3
    np.testing.assert_allclose(replayed, forward_kinematics(scene, "right", joints.positions), atol=1e-12)


def test_the_position_servos_track_the_exported_joints_at_its_rate(reach) -> None:
    scene = Scene.load("table")  # free space: nothing for the hand to touch
    times, phases, targets = grid(reach)
    joints = solve_joint_trajectory(scene, "right", targets, times, phases)
    model, data = scene.model, scene.data
    arm = scene.arm("right")
    data.qpos[arm.qpos] = joints.positions[0]
    data.ctrl[arm.actuators] = joints.positions[0]
    mujoco.mj_forward(model, data)
    measured = np.empty_like(targets)
    measured[0] = targets[0]
    for k in range(1, len(times)):
        data.ctrl[arm.actuators] = joints.positions[k]
        mujoco.mj_step(model, data, round((times[k] - times[k - 1]) / model.opt.timestep))
        measured[k, :3] = data.site_xpos[arm.site]
        mujoco.mju_mat2Quat(measured[k, 3:], data.site_xmat[arm.site])
    position, angle = errors(measured, targets)
    worst = int(np.argmax(position))
    print(f"\nservo-tracked: worst lag {position[worst] * 1e3:.1f} mm at phase {phases[worst]:.3f}")
    assert position.max() < SERVO_LAG and angle.max() < np.deg2rad(5.0)
    mujoco.mj_step(model, data, round(0.5 / model.opt.timestep))  # hold the last sample 0.5 s
    assert np.linalg.norm(data.site_xpos[arm.site] - targets[-1, :3]) < 1e-3
    assert not data.warning.number.any()


def test_an_unreachable_stretch_is_reported_by_its_phases_and_distance(scene, reach) -> None:
    times, phases, targets = grid(reach)
    far = targets.copy()
    moved = (phases < 0.6) & (phases > 0.3)
    far[moved, 0] += 0.6  # 60 cm farther forward: beyond the arm's reach
    joints = solve_joint_trajectory(scene, "right", far, times, phases)
    report = joints.report
    print(f"\n{report.summary()}")
    assert not report.within_tolerance
    (span,) = report.out_of_reach
    assert (span.first_phase, span.last_phase) == (phases[moved][0], phases[moved][-1])
    assert 0.3 < span.phase < 0.6 and span.distance > 0.1
    assert report.worst_position_error == span.distance
    limits = joints.limits
    assert np.all(joints.positions >= limits[:, 0]) and np.all(joints.positions <= limits[:, 1])
    position, _ = errors(joints.poses, targets)
    assert position[~moved].max() < 1e-3  # the rest is followed as before


def test_bad_inputs_name_the_problem(scene, reach) -> None:
    times, phases, targets = grid(reach)
    with pytest.raises(ValueError, match="zero quaternion"):
        bad = targets.copy()
        bad[5, 3:] = 0.0
        solve_joint_trajectory(scene, "right", bad, times, phases)
    with pytest.raises(ValueError, match="times of the poses must increase"):
        solve_joint_trajectory(scene, "right", targets, times[::-1], phases)
    with pytest.raises(ValueError, match=r"need \(n, 7\) poses"):
        solve_joint_trajectory(scene, "right", targets[:, :3], times, phases)
    with pytest.raises(ValueError, match="position_tolerance"):
        solve_joint_trajectory(scene, "right", targets, times, phases, position_tolerance=0.0)
    with pytest.raises(ValueError, match="has 7 joints, got 3 columns"):
        forward_kinematics(scene, "right", np.zeros((2, 3)))


@pytest.mark.skipif(
    importlib.util.find_spec("gym_aloha") is None, reason="gym-aloha is not installed (make robots)"
)
def test_a_six_joint_arm_of_another_robot_is_solved_too() -> None:
    scene = Scene.load("aloha/reach")  # two ViperX arms of 6 joints, no wrist sensors
    times = np.linspace(0.0, 1.0, 101)
    for arm in ("left", "right"):
        home = site_pose(scene, arm)
        targets = np.tile(home, (len(times), 1))
        targets[:, 0] += 0.08 * times  # [m] forward and up over a bump
        targets[:, 2] += 0.05 * np.sin(np.pi * times)
        joints = solve_joint_trajectory(scene, arm, targets, times, 1.0 - times)
        assert joints.positions.shape == (101, 6) and joints.report.within_tolerance, joints.report.summary()
        limits = joints.limits
        assert np.all(joints.positions >= limits[:, 0]) and np.all(joints.positions <= limits[:, 1])


def test_manipulability_is_yoshikawa_s_measure_of_the_hand_position_jacobian() -> None:
    scene = Scene.load("reach")
    home = scene.model.key_qpos[scene.home_key][scene.arm("right").qpos]
    rng = np.random.default_rng(0)
    configurations = home + rng.normal(0.0, 0.2, (4, len(home)))
    step = 1e-6
    for q, value in zip(configurations, manipulability(scene, "right", configurations), strict=True):
        jacobian = np.empty((3, len(q)))  # central differences of the hand's position
        for j in range(len(q)):
            offset = np.zeros(len(q))
            offset[j] = step
            ahead, behind = forward_kinematics(scene, "right", np.stack([q + offset, q - offset]))[:, :3]
            jacobian[:, j] = (ahead - behind) / (2 * step)
        assert value == pytest.approx(np.sqrt(np.linalg.det(jacobian @ jacobian.T)), rel=1e-5)
        assert value > 0.0
    stretched = np.zeros((1, len(home)))  # every joint at zero: the arm hangs straight, a singularity
    assert manipulability(scene, "right", stretched)[0] < 0.2 * manipulability(scene, "right", home[None])[0]
