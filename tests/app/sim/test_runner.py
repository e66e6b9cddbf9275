"""SkillRunner stepped by a SimulationLoop in the reach scene: pause/hold, correct + accept,
online via-points, resets, the loop's thread.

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
from app.sim.loop import SimulationLoop, Snapshot
from app.sim.runner import SkillRunner
from app.sim.scene import Scene, SceneError
from tests.app.sim.test_controller import offset_pose, reaching_skill
from tests.support.waiting import wait_for
from vmp import quaternion as quat
from vmp.exceptions import PhaseRangeError, ViaPointError
from vmp.taskspace import PoseViaPoint


@pytest.fixture
def runner() -> SkillRunner:
    scene = Scene.load("table")  # free space in front of the hands
    home = site_pose(scene, "right")
    skill = reaching_skill(home, offset_pose(home, [0.10, 0.0, -0.10], [0.0, 0.3, 0.0]))
    return SkillRunner(scene, skill)


@pytest.fixture
def loop(runner: SkillRunner) -> SimulationLoop:
    return SimulationLoop(runner, realtime=False, snapshot_hz=100.0)


def hand(runner: SkillRunner) -> np.ndarray:
    return site_pose(runner.scene, runner.arm)


def test_pause_and_hold_keep_the_hand_still(runner: SkillRunner, loop: SimulationLoop) -> None:
    runner.play()
    loop.run_for(0.5)
    x, paused_at = runner.phase, hand(runner)
    runner.pause()
    loop.run_for(0.5)
    settled = hand(runner)
    loop.run_for(0.5)
    assert runner.state == "paused" and runner.phase == x
    assert np.linalg.norm(settled[:3] - paused_at[:3]) < 0.025  # measured 12.9 mm (servo lag)
    assert np.linalg.norm(hand(runner)[:3] - settled[:3]) < 1e-3  # measured 0.01 mm
    runner.resume()
    loop.run_for(0.1)
    held_at = hand(runner)
    runner.hold()
    loop.run_for(1.0)
    assert runner.state == "holding"
    assert np.linalg.norm(hand(runner)[:3] - held_at[:3]) < 2e-3  # measured 0.01 mm


def test_correct_and_accept_replans_through_the_corrected_pose(
    runner: SkillRunner, loop: SimulationLoop
) -> None:
    runner.play()
    loop.run_for(0.4)
    runner.hold()
    loop.run_for(0.1)
    x = runner.phase
    corrected = offset_pose(hand(runner), [0.0, 0.03, 0.03], [0.1, 0.0, 0.0])
    runner.correct(corrected[:3], corrected[3:])
    loop.run_for(1.0)
    assert np.linalg.norm(hand(runner)[:3] - corrected[:3]) < 2e-3
    point = runner.accept()
    assert point.x == x and any(p.x == x for p in runner.skill.via_points)
    planned = runner.skill.mean([x])[0]
    np.testing.assert_allclose(planned[:3], hand(runner)[:3], atol=1e-9)
    assert quat.geodesic_distance(planned[3:], hand(runner)[3:]) < 1e-6
    assert np.linalg.norm(planned[:3] - corrected[:3]) < 2e-3
    runner.resume()
    loop.run_for(1.5)
    assert runner.state == "finished"
    assert np.linalg.norm(hand(runner)[:3] - runner.skill.mean([0.0])[0, :3]) < 1e-3


def test_online_via_point_is_met_without_velocity_jump(runner: SkillRunner, loop: SimulationLoop) -> None:
    snapshots: list[Snapshot] = []
    loop.subscribe(snapshots.append)
    runner.play()
    loop.run_for(0.3)
    via = runner.skill.mean([0.4])[0, :3] + [0.0, 0.04, 0.0]
    runner.add_via_point(PoseViaPoint(0.4, position=via))
    np.testing.assert_allclose(runner.skill.position.mean([0.4])[0], via, atol=1e-9)
    loop.run_for(1.2)
    assert runner.state == "finished" and loop.resets == 0
    positions = np.array([s.hand_poses["right"][:3] for s in snapshots])
    assert np.linalg.norm(positions - via, axis=1).min() < 0.025  # measured 16.5 mm (servo lag)
    velocities = np.diff(positions, axis=0) / runner.control_dt
    jumps = np.linalg.norm(np.diff(velocities, axis=0), axis=1)
    assert jumps.max() < 0.1  # [m/s per tick]; measured 0.057 (0.010 without the via-point)


@pytest.mark.parametrize("bad", [np.nan, 1e4])
def test_nan_or_exploding_state_resets_to_home(runner: SkillRunner, loop: SimulationLoop, bad: float) -> None:
    runner.play()
    loop.run_for(0.3)
    runner.scene.data.qvel[runner.scene.arm("right").qvel[0]] = bad
    with pytest.warns(RuntimeWarning, match="reset to home"):
        loop.run_for(0.05)
    data, model = runner.scene.data, runner.scene.model
    assert runner.state == "reset" and loop.resets == 1 and runner.phase == 1.0
    assert np.all(np.isfinite(data.qpos)) and np.all(np.isfinite(data.qvel))
    np.testing.assert_allclose(data.qpos, model.key_qpos[runner.scene.home_key], atol=1e-3)
    runner.play()
    loop.run_for(0.1)
    assert runner.state == "playing" and runner.phase < 1.0


def test_unreachable_target_saturates(runner: SkillRunner, loop: SimulationLoop) -> None:
    far = hand(runner)
    runner.correct(far[:3] + np.array([1.0, 0.0, 0.0]), far[3:])
    loop.run_for(1.0)
    data, model = runner.scene.data, runner.scene.model
    assert runner.state == "holding" and loop.resets == 0
    assert np.all(np.isfinite(data.qpos)) and np.abs(data.qvel).max() < 0.5  # measured 0.027
    assert np.linalg.norm(hand(runner)[:3] - far[:3]) < 1.0  # measured 0.82 m: arm stretched
    indices = runner.scene.arm("right").qpos
    joints = [int(np.flatnonzero(model.jnt_qposadr == i)[0]) for i in indices]
    low, high = model.jnt_range[joints].T
    assert np.all(data.qpos[indices] >= low - 0.05) and np.all(data.qpos[indices] <= high + 0.05)


def test_seek_speed_and_phase_stopping(runner: SkillRunner, loop: SimulationLoop) -> None:
    runner.seek(0.5)
    runner.set_speed(2.0)
    runner.play()
    loop.run_for(0.1)
    assert runner.phase == pytest.approx(0.3)
    runner.alpha_error = 1e3  # [1/m]: the servo lag after the seek slows the phase
    loop.run_for(0.1)
    assert 0.28 < runner.phase < 0.3  # measured 0.294, i.e. 3 % of the nominal 0.2 advance


def test_thread_runs_in_real_time_and_stops(runner: SkillRunner) -> None:
    loop = SimulationLoop(runner, realtime=True, snapshot_hz=100.0)
    began = time.perf_counter()
    loop.start()
    try:
        loop.call(runner.play)
        playing = wait_for(
            lambda: (s := loop.latest()) is not None and s.status.phase < 0.8 and s, timeout=10.0
        )
        assert playing.time <= time.perf_counter() - began + 0.05  # paced: never ahead of the wall clock
        loop.call(runner.hold)
        point = loop.call(runner.accept)
        assert 0.0 < point.x < 0.8
        wait_for(lambda: (s := loop.latest()) is not None and s.status.stage == "holding", timeout=10.0)
    finally:
        loop.close()
    latest = loop.latest()
    assert latest is not None and latest.body_poses.shape == (runner.scene.model.nbody, 7)
    assert not any(t.name == "SimulationLoop" for t in threading.enumerate())


def test_a_command_error_reaches_the_caller_and_changes_nothing(runner: SkillRunner) -> None:
    loop = SimulationLoop(runner, realtime=True)
    loop.start()
    try:
        loop.call(lambda: runner.set_skill(None))
        with pytest.raises(RuntimeError, match="no skill to play"):
            loop.call(runner.play)
        with pytest.raises(PhaseRangeError):
            loop.call(lambda: runner.seek(1.5))
        assert loop.call(lambda: (runner.state, runner.phase)) == ("idle", 1.0)
    finally:
        loop.close()


def test_failed_tick_in_the_thread_resets_and_keeps_running(runner: SkillRunner) -> None:
    command = runner.controller.command
    calls = []

    def failing_once(*args: object, **kwargs: object) -> np.ndarray:
        calls.append(None)
        if len(calls) == 1:
            raise RuntimeError("injected IK failure")
        return command(*args, **kwargs)

    runner.controller.command = failing_once  # type: ignore[method-assign]
    loop = SimulationLoop(runner, realtime=False)
    with pytest.warns(RuntimeWarning, match="injected IK failure"):
        loop.start()
        try:
            wait_for(lambda: len(calls) > 5, timeout=10.0)
        finally:
            loop.close()
    assert loop.resets == 1 and runner.state == "reset"


def test_push_applies_the_force_for_its_duration(runner: SkillRunner, loop: SimulationLoop) -> None:
    body = runner.scene.model.body("right_forearm").id
    loop.push("right_forearm", [0.0, 0.0, -20.0], 0.1)
    loop.run_for(0.05)
    np.testing.assert_array_equal(runner.scene.data.xfrc_applied[body, :3], [0.0, 0.0, -20.0])
    loop.run_for(0.1)
    np.testing.assert_array_equal(runner.scene.data.xfrc_applied[body], 0.0)
    with pytest.raises(SceneError, match="no body named 'elbow_of_nobody'"):
        loop.push("elbow_of_nobody", [0.0, 0.0, 1.0], 0.1)
    with pytest.raises(SceneError, match="a push of 300 N is too strong; at most 200 N"):
        loop.push("right_forearm", [0.0, 0.0, 300.0], 0.1)


def test_snapshots_are_read_only(loop: SimulationLoop) -> None:
    loop.run_for(0.05)
    snapshot = loop.latest()
    assert snapshot is not None and snapshot.status.stage == "idle" and snapshot.resets == 0
    for array in (snapshot.qpos, snapshot.body_poses, snapshot.hand_poses["right"]):
        with pytest.raises(ValueError, match="read-only"):
            array[0] = 1.0


def test_online_via_point_behind_the_phase_is_refused(runner: SkillRunner, loop: SimulationLoop) -> None:
    runner.play()
    loop.run_for(0.5)
    with pytest.raises(ViaPointError):
        runner.add_via_point(PoseViaPoint(0.6, orientation=hand(runner)[3:]))
    assert runner.state == "playing"


def test_a_command_queued_while_the_loop_closes_still_runs(runner: SkillRunner) -> None:
    release, in_tick = threading.Event(), threading.Event()
    tick = runner.tick

    def held_tick() -> None:  # the loop's thread waits inside a tick until released
        in_tick.set()
        release.wait(10.0)
        tick()

    runner.tick = held_tick  # type: ignore[method-assign]
    loop = SimulationLoop(runner, realtime=False)
    loop.start()
    results: list[float] = []
    wait_for(in_tick.is_set, timeout=10.0)
    caller = threading.Thread(target=lambda: results.append(loop.call(lambda: runner.phase)))
    caller.start()
    wait_for(lambda: len(loop._commands) == 1, timeout=10.0)  # queued behind the held tick
    closer = threading.Thread(target=loop.close)
    closer.start()
    wait_for(loop._stop.is_set, timeout=10.0)  # close() has begun: the thread ends after this tick
    release.set()
    closer.join(10.0)
    caller.join(10.0)
    assert results == [1.0] and not loop.running  # the command ran after the thread ended
