"""Trimming a teach recording to the hand's motion, on arrays and through the Recorder."""

from __future__ import annotations

import math

import numpy as np
import pytest

from app.errors import ConflictError
from app.sim.recording import MOTION_THRESHOLD, Recorder, trim_idle
from vmp.exceptions import ShapeError

RATE = 30.0  # [Hz], the snapshot rate
ORIGIN = np.array([0.4, -0.2, 1.0, 1.0, 0.0, 0.0, 0.0])


def session(wait_before: float, move: float, wait_after: float, distance: float = 0.09, noise: float = 3e-4):
    """(times, poses): the hand at rest, a minimum-jerk move of ``distance`` along y in ``move``
    seconds, at rest again; positions jitter by up to ``noise`` [m] (servo noise)."""
    rng = np.random.default_rng(0)
    times = np.arange(0.0, wait_before + move + wait_after, 1.0 / RATE)
    s = np.clip((times - wait_before) / move, 0.0, 1.0)
    poses = np.tile(ORIGIN, (len(times), 1))
    poses[:, 1] += distance * (10 * s**3 - 15 * s**4 + 6 * s**5)
    poses[:, :3] += rng.uniform(-noise, noise, (len(times), 3))
    return times + 12.5, poses  # simulation time does not start at 0


def test_a_9_cm_drag_then_40_s_of_waiting_keeps_the_drag_only() -> None:
    times, poses = session(wait_before=3.0, move=1.0, wait_after=40.0)
    motion = trim_idle(times, poses, ORIGIN)
    # minimum jerk is within 2 mm of its ends for the first and last 14 % of the move (0.72 s
    # of 1 s are farther); one sample at rest (1/30 s) is kept at each end
    assert motion.duration == pytest.approx(0.72 + 1 / RATE, abs=0.04), motion.duration
    assert motion.times[0] == 0.0 and np.all(np.diff(motion.times) > 0)
    assert motion.idle_before == pytest.approx(3.14, abs=0.04)
    assert motion.idle_after == pytest.approx(40.14, abs=0.04)
    assert motion.idle_before + motion.duration + motion.idle_after == pytest.approx(times[-1] - times[0])
    # the ends are at rest: the first sample within the threshold of the start, the last of the end
    assert np.linalg.norm(motion.poses[0, :3] - ORIGIN[:3]) <= MOTION_THRESHOLD
    assert np.linalg.norm(motion.poses[1, :3] - ORIGIN[:3]) > MOTION_THRESHOLD
    assert np.linalg.norm(motion.poses[-1, :3] - poses[-1, :3]) <= MOTION_THRESHOLD
    assert np.linalg.norm(motion.poses[-2, :3] - poses[-1, :3]) > MOTION_THRESHOLD
    assert motion.poses[-1, 1] - motion.poses[0, 1] == pytest.approx(0.09, abs=0.005)


def test_a_move_back_to_the_start_is_kept_whole() -> None:
    times = np.arange(0.0, 6.0, 1.0 / RATE)
    poses = np.tile(ORIGIN, (len(times), 1))
    there = (times > 1.0) & (times < 3.0)
    poses[there, 0] += 0.03 * np.sin(np.pi * (times[there] - 1.0) / 2.0)  # out 3 cm and back
    motion = trim_idle(times, poses, ORIGIN)
    assert motion.duration == pytest.approx(2.0, abs=0.1)
    assert motion.idle_before + motion.idle_after == pytest.approx(times[-1] - 2.0, abs=0.1)


def test_turning_the_hand_alone_counts_as_motion() -> None:
    times = np.arange(0.0, 4.0, 1.0 / RATE)
    angle = np.clip(times - 1.0, 0.0, 1.0) * math.radians(30.0)  # a 30 degree turn about z in 1 s
    poses = np.tile(ORIGIN, (len(times), 1))
    poses[:, 3], poses[:, 6] = np.cos(angle / 2.0), np.sin(angle / 2.0)
    motion = trim_idle(times, poses, ORIGIN)
    # 2 degrees of 30 are turned 1/15 s after the start and 1/15 s before the end
    assert motion.duration == pytest.approx(1.0 - 2 / 15, abs=0.04)
    assert motion.idle_after == pytest.approx(2.0, abs=0.1)


def test_a_recording_without_motion_is_refused() -> None:
    times, poses = session(wait_before=2.0, move=1.0, wait_after=1.0, distance=0.0015)
    with pytest.raises(ConflictError, match=r"did not move more than 2 mm or 2 degrees"):
        trim_idle(times, poses, ORIGIN)


def test_badly_shaped_arrays_are_refused() -> None:
    with pytest.raises(ShapeError, match=r"poses \(n, 7\), got \(3,\) and \(3, 3\)"):
        trim_idle(np.arange(3.0), np.zeros((3, 3)), ORIGIN)


def test_the_recorder_keeps_the_motion_and_counts_the_waiting_before_it() -> None:
    times, poses = session(wait_before=5.0, move=1.0, wait_after=10.0)
    recorder = Recorder(ORIGIN)
    for t, pose in zip(times[:100], poses[:100], strict=True):  # 3.3 s, still waiting
        recorder.add(float(t), pose)
    waiting = recorder.status()
    assert not waiting.started and waiting.n_samples == 0 and len(recorder.positions()) == 0
    for t, pose in zip(times[100:], poses[100:], strict=True):
        recorder.add(float(t), pose)
    recorder.add(float(times[50]), poses[50])  # an older time (a reset of the simulation): ignored
    status = recorder.status()
    assert status.started and status.displacement == pytest.approx(0.09, abs=0.001)
    # the last step of more than 2 mm comes ~0.83 s after the last sample at rest (5.14 s)
    assert status.seconds == pytest.approx(0.83, abs=0.1)
    assert status.seconds + status.idle == pytest.approx(times[-1] - times[0] - 5.14, abs=0.04)
    assert status.n_samples == len(recorder.positions())
    motion = recorder.finish()
    assert motion.duration == pytest.approx(0.72 + 1 / RATE, abs=0.04)
    assert motion.idle_before == pytest.approx(5.14, abs=0.04)
    assert motion.idle_before + motion.duration + motion.idle_after == pytest.approx(times[-1] - times[0])


def test_a_recorder_without_samples_is_refused() -> None:
    with pytest.raises(ConflictError, match="no samples"):
        Recorder(ORIGIN).finish()
