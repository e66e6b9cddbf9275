"""SkillRunner in the reach scene: pause/hold, correct + accept, online via-points, resets, thread.

Measured (MuJoCo 4.0.1, mink 1.3, the 1 s reaching skill of test_controller, 100 Hz control):
paused mid-motion at x = 0.5 the hand settles 12.9 mm further on (onto the skill's pose at x,
the servo lag) and then moves 0.01 mm in the last 0.5 s; held it drifts 0.01 mm in 1 s. After
correcting by 4.2 cm and accepting, the re-planned skill passes through the hand pose exactly
(0 mm). An online via-point at x = 0.4, 4 cm off the skill, added at x = 0.7: the re-planned mean
meets it exactly, the hand passes 16.5 mm from it (servo lag) and its velocity changes by at
most 0.057 m/s per tick (0.010 m/s without the via-point).
"""

from __future__ import annotations

import threading
import time

import numpy as np
import pytest

from app.sim.controller import site_pose
from app.sim.runner import SkillRunner, Snapshot
from app.sim.scene import Scene
from tests.app.sim.test_controller import offset_pose, reaching_skill
from vmp import quaternion as quat
from vmp.exceptions import ViaPointError
from vmp.taskspace import PoseViaPoint


@pytest.fixture
def runner() -> SkillRunner:
    scene = Scene.load("reach")
    home = site_pose(scene, "right")
    skill = reaching_skill(home, offset_pose(home, [0.10, 0.0, -0.10], [0.0, 0.3, 0.0]))
    return SkillRunner(scene, skill, realtime=False, snapshot_hz=100.0)


def hand(runner: SkillRunner) -> np.ndarray:
    return site_pose(runner.scene, runner.arm)


def test_pause_and_hold_keep_the_hand_still(runner: SkillRunner) -> None:
    runner.play()
    runner.step_for(0.5)
    x, paused_at = runner.phase, hand(runner)
    runner.pause()
    runner.step_for(0.5)
    settled = hand(runner)
    runner.step_for(0.5)
    assert runner.state == "paused" and runner.phase == x
    assert np.linalg.norm(settled[:3] - paused_at[:3]) < 0.025  # measured 12.9 mm (servo lag)
    assert np.linalg.norm(hand(runner)[:3] - settled[:3]) < 1e-3  # measured 0.01 mm
    runner.resume()
    runner.step_for(0.1)
    held_at = hand(runner)
    runner.hold()
    runner.step_for(1.0)
    assert runner.state == "holding"
    assert np.linalg.norm(hand(runner)[:3] - held_at[:3]) < 2e-3  # measured 0.01 mm


def test_correct_and_accept_replans_through_the_corrected_pose(runner: SkillRunner) -> None:
    runner.play()
    runner.step_for(0.4)
    runner.hold()
    runner.step_for(0.1)
    x = runner.phase
    corrected = offset_pose(hand(runner), [0.0, 0.03, 0.03], [0.1, 0.0, 0.0])
    runner.correct(corrected[:3], corrected[3:])
    runner.step_for(1.0)
    assert np.linalg.norm(hand(runner)[:3] - corrected[:3]) < 2e-3
    point = runner.accept()
    assert point.x == x and any(p.x == x for p in runner.skill.via_points)
    planned = runner.skill.mean([x])[0]
    np.testing.assert_allclose(planned[:3], hand(runner)[:3], atol=1e-9)
    assert quat.geodesic_distance(planned[3:], hand(runner)[3:]) < 1e-6
    assert np.linalg.norm(planned[:3] - corrected[:3]) < 2e-3
    runner.resume()
    runner.step_for(1.5)
    assert runner.state == "finished"
    assert np.linalg.norm(hand(runner)[:3] - runner.skill.mean([0.0])[0, :3]) < 1e-3


def test_online_via_point_is_met_without_velocity_jump(runner: SkillRunner) -> None:
    snapshots: list[Snapshot] = []
    runner.subscribe(snapshots.append)
    runner.play()
    runner.step_for(0.3)
    via = runner.skill.mean([0.4])[0, :3] + [0.0, 0.04, 0.0]
    runner.add_via_point(PoseViaPoint(0.4, position=via))
    np.testing.assert_allclose(runner.skill.position.mean([0.4])[0], via, atol=1e-9)
    runner.step_for(1.2)
    assert runner.state == "finished" and runner.resets == 0
    positions = np.array([s.hand_poses["right"][:3] for s in snapshots])
    assert np.linalg.norm(positions - via, axis=1).min() < 0.025  # measured 16.5 mm (servo lag)
    velocities = np.diff(positions, axis=0) / runner.control_dt
    jumps = np.linalg.norm(np.diff(velocities, axis=0), axis=1)
    assert jumps.max() < 0.1  # [m/s per tick]; measured 0.057 (0.010 without the via-point)


@pytest.mark.parametrize("bad", [np.nan, 1e4])
def test_nan_or_exploding_state_resets_to_home(runner: SkillRunner, bad: float) -> None:
    runner.play()
    runner.step_for(0.3)
    runner.scene.data.qvel[runner.scene.arm("right").qvel[0]] = bad
    with pytest.warns(RuntimeWarning, match="reset to home"):
        runner.step_for(0.05)
    data, model = runner.scene.data, runner.scene.model
    assert runner.state == "reset" and runner.resets == 1 and runner.phase == 1.0
    assert np.all(np.isfinite(data.qpos)) and np.all(np.isfinite(data.qvel))
    np.testing.assert_allclose(data.qpos, model.key_qpos[runner.scene.home_key], atol=1e-3)
    runner.play()
    runner.step_for(0.1)
    assert runner.state == "playing" and runner.phase < 1.0


def test_unreachable_target_saturates(runner: SkillRunner) -> None:
    far = hand(runner)
    runner.correct(far[:3] + np.array([1.0, 0.0, 0.0]), far[3:])
    runner.step_for(1.0)
    data, model = runner.scene.data, runner.scene.model
    assert runner.state == "holding" and runner.resets == 0
    assert np.all(np.isfinite(data.qpos)) and np.abs(data.qvel).max() < 0.5  # measured 0.027
    assert np.linalg.norm(hand(runner)[:3] - far[:3]) < 1.0  # measured 0.82 m: arm stretched
    indices = runner.scene.arm("right").qpos
    joints = [int(np.flatnonzero(model.jnt_qposadr == i)[0]) for i in indices]
    low, high = model.jnt_range[joints].T
    assert np.all(data.qpos[indices] >= low - 0.05) and np.all(data.qpos[indices] <= high + 0.05)


def test_seek_speed_and_phase_stopping(runner: SkillRunner) -> None:
    runner.seek(0.5)
    runner.set_speed(2.0)
    runner.play()
    runner.step_for(0.1)
    assert runner.phase == pytest.approx(0.3)
    runner.alpha_error = 1e3  # [1/m]: the servo lag after the seek slows the phase
    runner.step_for(0.1)
    assert 0.28 < runner.phase < 0.3  # measured 0.294, i.e. 3 % of the nominal 0.2 advance


def test_thread_runs_in_real_time_and_stops(runner: SkillRunner) -> None:
    runner.realtime = True
    runner.start()
    try:
        runner.play()
        time.sleep(0.3)
        runner.hold()
        point = runner.accept()
        assert 0.0 < point.x < 1.0
    finally:
        runner.close()
    latest = runner.latest()
    assert latest is not None and latest.state == "holding"
    assert 0.1 < latest.time < 1.0  # paced to the wall clock (flat out would be ~2 s)
    assert latest.body_poses.shape == (runner.scene.model.nbody, 7)
    assert not any(t.name == "SkillRunner" for t in threading.enumerate())


def test_failed_tick_in_the_thread_resets_and_keeps_running(runner: SkillRunner) -> None:
    command = runner.controller.command
    calls = []

    def failing_once(*args: object, **kwargs: object) -> np.ndarray:
        calls.append(None)
        if len(calls) == 1:
            raise RuntimeError("injected IK failure")
        return command(*args, **kwargs)

    runner.controller.command = failing_once  # type: ignore[method-assign]
    with pytest.warns(RuntimeWarning, match="injected IK failure"):
        runner.start()
        time.sleep(0.2)
        runner.close()
    assert runner.resets == 1 and len(calls) > 5


def test_online_via_point_behind_the_phase_is_refused(runner: SkillRunner) -> None:
    runner.play()
    runner.step_for(0.5)
    with pytest.raises(ViaPointError):
        runner.add_via_point(PoseViaPoint(0.6, orientation=hand(runner)[3:]))
    assert runner.state == "playing"
