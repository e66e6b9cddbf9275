"""Adaptive force control of the wiping hand (thesis sec. 5.2.1-5.2.2) in the wiping scene.

Measured (MuJoCo 4.0.1, seed 0, default gains, F_d = 8 N, 45-degree board): from 2 s to 5 s of
normal-mode wiping the normal force averages 8.00 N with 0.65-0.7 N RMS error, the in-plane
tracking error is 8.6 mm RMS (11 mm max; friction 0.8 drags the sponge), the tool tilt 0.74
degrees RMS. With the board moving (3 / 4 / 2 cm, tilts of 10 and 8 degrees, periods 4-6 s) the
tracking error in board coordinates is the same 8.6 mm RMS and the force 7.95 N mean (1.4 N RMS
error). Limp arm (kp = kd = 0): joint drift below 1e-10 rad in 1 s; a 5 N push on the forearm
for 0.3 s moves the hand 15 cm (0.04 mm at full stiffness).
"""

from __future__ import annotations

from typing import cast

import mujoco
import numpy as np
import pytest
import torch

from app.sim.scene import Scene
from app.sim.wiping import (
    BOARD_POSE,
    CompliantWiping,
    ForceControlGains,
    Push,
    WipingPattern,
    detector_from_normal,
    fit_force_model,
    joint_gains,
    pose_rotation,
)
from vmp import quaternion as quat
from vmp.control import Mode, StiffnessSchedule

TARGET = 8.0  # [N]
FORCE_MEAN_TOL = 0.3  # [N], measured 0.00-0.05
FORCE_RMS_TOL = 1.2  # [N], measured 0.65-0.7 (static), 1.4 (moving board: 2.0 allowed)
TRACKING_TOL = 0.012  # [m] RMS, measured 8.6 mm


@pytest.fixture(scope="module")
def pattern() -> WipingPattern:
    return WipingPattern.learn(0)


def test_pattern_is_a_periodic_ellipse_of_about_7_cm(pattern: WipingPattern) -> None:
    xy = np.array([pattern.local(t)[0] for t in np.linspace(0.0, pattern.period, 200)])
    radii = np.linalg.norm(xy, axis=1)
    assert 1.9 < pattern.period < 2.1
    assert 0.06 < radii.max() < 0.08 and 0.04 < radii.min() < 0.06  # 7 x 4.9 cm semi-axes
    assert np.allclose(pattern.local(0.3)[0], pattern.local(0.3 + pattern.period)[0], atol=1e-9)


def test_schedule_drives_the_actuator_gains_exactly(pattern: WipingPattern) -> None:
    scene = Scene.load("wiping")
    arm = scene.arm("right")
    kp0, kd0 = joint_gains(scene.model, arm.actuators)
    gains = ForceControlGains()
    wiping = CompliantWiping(scene, pattern, gains=gains, approach=0.5)
    reference = StiffnessSchedule(
        gains.force_kp,
        gains.force_kd,
        gains.force_ki,
        rise_rate=gains.force_kp / gains.rise_time,
        fall_rate=gains.force_kp / gains.fall_time,
    )
    normal, adaptive = cast(Mode, "normal"), cast(Mode, "adaptive")
    modes = [normal] * 20 + [adaptive] * 30 + [normal] * 60 + [adaptive] * 10
    seen = []
    for mode in modes:
        wiping.forced_mode = mode
        record = wiping.step()
        expected = reference.step(wiping.dt, mode)
        assert record.kp == pytest.approx(expected.kp, abs=1e-15)
        assert record.stiffness == pytest.approx(reference.factor, abs=1e-12)
        gain = scene.model.actuator_gainprm[arm.actuators, 0]
        np.testing.assert_allclose(gain, record.stiffness * kp0, rtol=1e-12, atol=1e-12)
        np.testing.assert_allclose(scene.model.actuator_biasprm[arm.actuators, 1], -gain)
        np.testing.assert_allclose(scene.model.actuator_biasprm[arm.actuators, 2], -record.stiffness * kd0)
        seen.append(record.stiffness)
    assert min(seen) == 0.0 and seen[49] == 0.0  # 0.3 s adaptive > 0.2 s fall time: zero stiffness
    assert seen[109] == 1.0  # 0.6 s normal > 0.5 s rise time: full again
    assert seen[51] == pytest.approx(wiping.dt * 2 / gains.rise_time)  # eq. 5.10 ramp from zero


def test_zero_stiffness_holds_under_gravity_compensation_and_moves_freely(pattern: WipingPattern) -> None:
    scene = Scene.load("wiping")
    arm = scene.arm("right")
    limp = CompliantWiping(scene, pattern, mode="adaptive", initial_stiffness=0.0, approach=0.0)
    assert np.all(scene.model.actuator_gainprm[arm.actuators, 0] == 0.0)
    assert np.all(scene.model.actuator_biasprm[arm.actuators, 1:3] == 0.0)
    q0 = scene.data.qpos[arm.qpos].copy()
    limp.run(1.0)
    assert np.max(np.abs(scene.data.qpos[arm.qpos] - q0)) < 1e-6  # measured < 1e-10 rad
    assert limp.log.records[-1].normal_force == pytest.approx(0.0, abs=0.5)  # in the air: noise only

    def pushed(stiffness: float) -> float:
        """Hand displacement [m] 1 s after a 5 N push of 0.3 s on the forearm, holding the home pose."""
        scene = Scene.load("wiping")
        CompliantWiping(scene, pattern, mode="adaptive", initial_stiffness=stiffness, approach=0.0)
        body = mujoco.mj_name2id(scene.model, mujoco.mjtObj.mjOBJ_BODY, "right_forearm")
        start = scene.data.site_xpos[arm.site].copy()
        for k in range(500):  # 1 s of physics, ctrl = home
            scene.data.xfrc_applied[body, :3] = (0.0, 0.0, 5.0) if k < 150 else 0.0
            mujoco.mj_step(scene.model, scene.data)
        return float(np.linalg.norm(scene.data.site_xpos[arm.site] - start))

    assert pushed(0.0) > 0.05  # measured 0.15 m
    assert pushed(1.0) < 0.001  # measured 0.04 mm


def test_normal_mode_keeps_the_force_and_follows_the_pattern(pattern: WipingPattern) -> None:
    wiping = CompliantWiping(Scene.load("wiping"), pattern, target_force=TARGET)
    log = wiping.run(5.0).between(2.0, 5.0)
    force = log.array("normal_force")
    assert abs(force.mean() - TARGET) < FORCE_MEAN_TOL
    assert np.sqrt(np.mean((force - TARGET) ** 2)) < FORCE_RMS_TOL
    assert np.sqrt(np.mean(log.array("tracking_error") ** 2)) < TRACKING_TOL
    assert np.degrees(np.sqrt(np.mean(log.array("tilt") ** 2))) < 2.0
    assert np.all(log.array("stiffness") == 1.0) and set(log.array("mode")) == {"normal"}
    # the hand goes round the stroke: its board (x, y) spans the ellipse
    hand = log.array("hand")
    assert np.ptp(hand[:, 0]) > 0.08 and np.ptp(hand[:, 1]) > 0.10


def test_pattern_stays_in_the_board_frame_when_the_board_tilts_and_moves(pattern: WipingPattern) -> None:
    def board(t: float) -> np.ndarray:
        position = BOARD_POSE[:3] + np.array(
            [
                0.03 * np.sin(2 * np.pi * t / 4),
                0.04 * np.sin(2 * np.pi * t / 5),
                0.02 * np.sin(2 * np.pi * t / 6),
            ]
        )
        tilt = quat.exp(
            [np.radians(10.0) * np.sin(2 * np.pi * t / 4), np.radians(8.0) * np.sin(2 * np.pi * t / 5), 0.0]
        )
        return np.concatenate([position, quat.multiply(tilt, BOARD_POSE[3:])])

    wiping = CompliantWiping(Scene.load("wiping"), pattern, board_motion=board, target_force=TARGET)
    log = wiping.run(5.0).between(2.0, 5.0)
    assert np.sqrt(np.mean(log.array("tracking_error") ** 2)) < TRACKING_TOL  # measured 8.6 mm
    force = log.array("normal_force")
    assert abs(force.mean() - TARGET) < 2 * FORCE_MEAN_TOL and np.sqrt(np.mean((force - TARGET) ** 2)) < 2.0
    # in the world the hand follows the board: the board's own normal turned by up to 10 degrees
    normals = np.array([pose_rotation(board(r.time))[:, 2] for r in log.records])
    assert np.degrees(np.arccos(np.clip(normals @ pose_rotation(BOARD_POSE)[:, 2], -1, 1))).max() > 8.0
    assert np.degrees(np.sqrt(np.mean(log.array("tilt") ** 2))) < 2.0


def test_score_drops_and_the_abnormal_score_crosses_the_threshold_on_a_push(pattern: WipingPattern) -> None:
    threads = torch.get_num_threads()
    torch.set_num_threads(1)
    try:
        normal = CompliantWiping(Scene.load("wiping"), pattern, seed=1).run(6.0)
        model = fit_force_model(normal.between(0.3, 4.5), seed=0, n_steps=150)
        held_out = model.log_prob(*normal.between(4.5, 6.0).windows(model.window))
        detector = detector_from_normal(held_out, 0.01, horizon=1.0, tolerance=0.5)
        world = pose_rotation(BOARD_POSE) @ np.array([0.0, 0.2, -0.1])
        push = Push(2.0, 2.0, (float(world[0]), float(world[1]), float(world[2])))
        wiping = CompliantWiping(
            Scene.load("wiping"), pattern, predictor=model, detector=detector, pushes=(push,)
        )
        log = wiping.run(4.0)
    finally:
        torch.set_num_threads(threads)
    times, abnormal, score = log.array("time"), log.array("abnormal_score"), log.array("score")
    before = (times >= 1.2) & (times < push.start)  # the horizon filled, no push yet
    during = (times >= push.start) & (times < push.end)
    assert np.all(abnormal[before] >= detector.threshold)
    assert np.any(abnormal[during] < detector.threshold)  # the alarm
    assert np.median(score[during]) < np.percentile(held_out, 1) < np.median(score[before])
    # the alarm switched to the adaptive mode and the stiffness fell to zero during the push
    assert "adaptive" in set(log.array("mode")[during]) and log.array("stiffness")[during].min() == 0.0
