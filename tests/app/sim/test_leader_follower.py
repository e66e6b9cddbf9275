"""CC-MP leader-follower tasks in real MuJoCo scenes: docking, wiping a moving board, bimanual carrying.

Measured (MuJoCo 4.0.1, mink, 100 Hz control, default options, lead 0.07 s):

* Docking (reach scene, right hand, 3 s approach, default target 12.9 cm and 20 degrees from
  home): 1.5 s after the approach ends the hand site is 0.02 mm / 0.003 degrees from the target;
  over the last second of the approach it comes in along the target's z axis with at most 8 mm
  lateral offset. Target jumped by 7.1 cm and 20 degrees at t = 1 s: 0.03 mm / 0.004 degrees
  from the new target at t = 4.5 s, the commanded hand pose moving at most 3.0 mm per tick
  (7.6 cm in one tick without the target smoothing).
* Wiping (wiping scene, default pattern: the decomposed circle stroke, an ellipse 10 x 7 cm
  turned in the board plane, 2.0 s period; press-in 6 mm), from 1 s after wiping begins:
  still board, RMS in-plane error of the sponge centre against the learned pattern in board
  coordinates 5.1 mm, sponge-board distance -2.0 to +0.1 mm (negative = pressed in); board
  moved 10 cm and tilted 15 degrees over 4 s: RMS 4.8 mm, distance -3.5 to +0.2 mm, hand
  orientation in the board frame within 1.0 degree at the end. The soft sponge weld lets the
  sponge turn up to 13 (still) / 30 (moving) degrees in the hand under friction; the
  sponge-centre measure is largely immune to that.
* Bimanual (bimanual scene, left hand leads the 3 s carrying VMP with a via-point 10 cm up):
  right hand's pose in the left hand's frame within 2.5 mm / 0.50 degrees of the learned
  relative pose throughout (2.1 mm / 0.43 degrees of it is the static sag under the board's
  weight); the left hand passes 9.3 cm above its start at the via-point's phase. Leader
  dragged 5.8 cm and 5.7 degrees mid-motion: 5.4 mm from the dragged pose after 1 s (sag),
  relative pose within 2.8 mm / 0.55 degrees, then the skill resumes and finishes.
"""

from __future__ import annotations

import threading

import numpy as np
import pytest

from app.sim.controller import site_pose
from app.sim.leader_follower import (
    BimanualTask,
    DockingTask,
    LeaderFollowerState,
    LeaderFollowerTask,
    PoseSmoother,
    check_pose,
    docking_demo,
)
from app.sim.loop import SimulationLoop
from app.sim.scene import Scene, SceneError
from app.sim.wiping import BoardWipingTask, wiping_pattern
from vmp import quaternion as quat
from vmp.ccmp import to_leader_frame
from vmp.exceptions import (
    ConfigError,
    NonFiniteError,
    QuaternionError,
    ShapeError,
    ViaPointError,
    VmpError,
)
from vmp.taskspace import PoseViaPoint

DT = 0.01


def step(loop: SimulationLoop, task: LeaderFollowerTask, seconds: float = DT) -> LeaderFollowerState:
    """Run ``task`` through ``loop`` (the loop's health check included) for ``seconds``."""
    loop.run_for(seconds)
    return task.state()


def moved(pose: np.ndarray, shift: list[float], rotvec: list[float]) -> np.ndarray:
    """(7,) ``pose`` shifted by ``shift`` [m] and turned by the world-frame ``rotvec`` [rad]."""
    return np.concatenate([pose[:3] + shift, quat.multiply(quat.exp(rotvec), pose[3:])])


# --------------------------------------------------------------------------- docking
@pytest.fixture(scope="module")
def docking() -> DockingTask:
    return DockingTask(Scene.load("reach"))


def test_docking_reaches_a_still_target_along_its_axis(docking: DockingTask) -> None:
    docking.reset()
    loop = SimulationLoop(docking, realtime=False)
    target = docking.target_pose()
    lateral, depth = [], []
    for _ in range(450):
        state = step(loop, docking)
        if 2.0 <= state.time <= 3.0:
            local = to_leader_frame(target, state.hand_poses["right"])
            lateral.append(np.linalg.norm(local[:2]))
            depth.append(local[2])
    assert state.stage == "docked" and state.phase == 0.0 and loop.resets == 0
    assert state.details["target_position_error"] < 0.01  # measured 0.02 mm
    assert state.details["target_orientation_error"] < np.deg2rad(3.0)  # measured 0.003 degrees
    assert max(lateral) < 0.015  # measured 8 mm: it comes in along the target's z axis
    assert depth[0] < -0.08 and depth[-1] > -0.01 and np.all(np.diff(depth) > -1e-3)


def test_docking_retargets_when_the_target_moves_mid_approach(docking: DockingTask) -> None:
    docking.reset()
    loop = SimulationLoop(docking, realtime=False)
    new_target = moved(docking.target_pose(), [0.04, -0.05, 0.03], [0.0, 0.0, np.deg2rad(20.0)])
    previous, steps = None, []
    for k in range(450):
        if k == 100:  # t = 1 s, a third of the approach
            docking.set_leader_pose(new_target)
        state = step(loop, docking)
        if previous is not None:
            steps.append(np.linalg.norm(state.targets["right"][:3] - previous))
        previous = state.targets["right"][:3].copy()
    np.testing.assert_allclose(state.leader_pose, new_target, atol=1e-9)
    assert state.details["target_position_error"] < 0.01  # measured 0.03 mm to the NEW target
    assert state.details["target_orientation_error"] < np.deg2rad(3.0)  # measured 0.004 degrees
    assert max(steps) < 0.01  # measured 3.0 mm per tick (the jump itself is 7.1 cm)


# --------------------------------------------------------------------------- wiping
def wipe(
    task: BoardWipingTask, seconds: float, motion: tuple[list[float], list[float]] | None = None
) -> dict:
    """Run ``task``; with ``motion`` = (shift [m], rotvec [rad]) the board moves there over 4 s
    from t = 3 s (cosine profile). Returns the figures from 1 s after wiping starts."""
    home = task.board_pose()
    loop = SimulationLoop(task, realtime=False)
    figures: dict[str, list[float]] = {"in_plane": [], "gap": [], "u": []}
    for k in range(round(seconds / DT)):
        if motion is not None and k * DT >= 3.0:
            s = 0.5 - 0.5 * np.cos(np.pi * min((k * DT - 3.0) / 4.0, 1.0))
            task.set_board_pose(moved(home, list(s * np.array(motion[0])), list(s * np.array(motion[1]))))
        state = step(loop, task)
        if state.stage == "wiping" and state.time >= task.approach_time + 1.0:
            figures["in_plane"].append(state.details["in_plane_error"])
            figures["gap"].append(state.details["surface_distance"])
            figures["u"].append(to_leader_frame(state.leader_pose, task.tool_pose()[:3])[0])
    assert loop.resets == 0
    return {
        "rms": float(np.sqrt(np.mean(np.square(figures["in_plane"])))),
        "gap": (min(figures["gap"]), max(figures["gap"])),
        "span": float(np.ptp(figures["u"])),
        "state": state,
    }


def test_wiping_follows_the_pattern_on_a_still_board() -> None:
    task = BoardWipingTask(Scene.load("wiping"))
    result = wipe(task, 7.0)
    pattern_span = np.ptp(task.pattern_local(np.linspace(0, 2 * np.pi, 200))[:, 0])
    assert result["rms"] < 0.01  # measured 5.1 mm RMS in board coordinates
    assert -0.004 < result["gap"][0] and result["gap"][1] < 0.002  # measured -2.0 .. +0.1 mm
    assert result["span"] > 0.8 * pattern_span  # the sponge really traces the pattern


def test_wiping_pattern_moves_and_tilts_with_the_board() -> None:
    task = BoardWipingTask(Scene.load("wiping"))
    tilt = np.deg2rad(15.0)
    result = wipe(task, 9.0, ([0.0, -0.06, 0.08], [tilt, 0.0, 0.0]))  # 10 cm and 15 degrees
    state = result["state"]
    assert state.details["board_tilt"] == pytest.approx(tilt, abs=1e-6)
    assert state.details["board_z"] == pytest.approx(0.85 + 0.08, abs=1e-9)
    assert result["rms"] < 0.01  # measured 4.8 mm RMS in board coordinates
    assert -0.005 < result["gap"][0] and result["gap"][1] < 0.002  # measured -3.5 .. +0.2 mm
    assert state.relative_orientation_error < np.deg2rad(5.0)  # measured 1.0 degree: flat on the board


# --------------------------------------------------------------------------- bimanual
def test_bimanual_keeps_the_relative_pose_through_a_leader_via_point() -> None:
    task = BimanualTask(Scene.load("bimanual"))
    start = task.skill.mean([1.0])[0]
    via = start[:3] + np.array([0.0, 0.0, 0.10])
    task.add_via_point(PoseViaPoint(0.5, position=via))
    learned = task.relative_pose
    loop = SimulationLoop(task, realtime=False)
    position_errors, angle_errors, heights = [], [], []
    for _ in range(350):
        state = step(loop, task)
        position_errors.append(state.relative_position_error)
        angle_errors.append(state.relative_orientation_error)
        heights.append((abs(state.phase - 0.5), state.hand_poses["left"][2]))
    assert state.stage == "finished" and loop.resets == 0
    assert max(position_errors) < 0.005  # measured 2.5 mm
    assert max(angle_errors) < np.deg2rad(2.0)  # measured 0.50 degrees
    assert min(heights)[1] > start[2] + 0.08  # measured 9.3 cm above the start at x = 0.5
    # the learned relative pose is the grasps' relative pose at home, measured independently
    home = Scene.load("bimanual")
    grasps = to_leader_frame(site_pose(home, "left"), site_pose(home, "right"))
    np.testing.assert_allclose(learned[:3], grasps[:3], atol=1e-9)
    assert quat.geodesic_distance(learned[3:], grasps[3:]) < 1e-6


def test_bimanual_dragged_leader_keeps_the_follower_and_resumes() -> None:
    task = BimanualTask(Scene.load("bimanual"))
    loop = SimulationLoop(task, realtime=False)
    x = step(loop, task, 1.0).phase
    dragged = moved(task.state().leader_pose, [0.0, 0.03, 0.05], [0.0, 0.0, 0.1])
    task.set_leader_pose(dragged)
    state = step(loop, task, 1.0)
    assert state.stage == "manual" and state.phase == x  # the skill waits
    assert np.linalg.norm(state.hand_poses["left"][:3] - dragged[:3]) < 0.01
    assert state.relative_position_error < 0.005 and state.relative_orientation_error < np.deg2rad(2.0)
    with pytest.raises(ViaPointError, match="ahead of the current phase"):
        task.add_via_point(PoseViaPoint(x + 0.1, position=dragged[:3]))
    task.release_leader()
    state = step(loop, task, 3.0)
    assert state.stage == "finished" and state.relative_position_error < 0.005


# --------------------------------------------------------------------------- robustness
def test_non_finite_state_resets_with_a_warning(docking: DockingTask) -> None:
    docking.reset()
    loop = SimulationLoop(docking, realtime=False)
    step(loop, docking, 0.5)
    docking.scene.data.qvel[3] = np.nan
    with pytest.warns(RuntimeWarning, match="reset to home"):
        state = step(loop, docking)
    assert loop.resets == 1 and state.time == pytest.approx(DT)  # restarted from home
    assert np.all(np.isfinite(docking.scene.data.qpos))
    assert np.isfinite(step(loop, docking).relative_position_error)


def test_leader_pose_from_another_thread(docking: DockingTask) -> None:
    docking.reset()
    poses = [moved(docking.target_pose(), [0.0, 0.0, 0.002 * i], [0.0, 0.0, 0.0]) for i in range(50)]
    errors: list[BaseException] = []
    loop = SimulationLoop(docking, realtime=False)

    def drag() -> None:
        try:
            for pose in poses:
                loop.call(lambda pose=pose: docking.set_leader_pose(pose))
        except BaseException as error:  # pragma: no cover - reported below
            errors.append(error)

    loop.start()
    try:
        thread = threading.Thread(target=drag)
        thread.start()
        thread.join(10.0)
        assert not errors and not thread.is_alive()
        np.testing.assert_allclose(loop.call(docking.target_pose), poses[-1])
    finally:
        loop.close()
    step(loop, docking)
    np.testing.assert_allclose(docking.state().leader_pose[:3], poses[-1][:3], atol=0.05)


@pytest.mark.parametrize(
    ("value", "error", "message"),
    [
        ([0.5, 0.0, 0.9], ShapeError, r"must have shape \(7,\)"),
        (np.zeros((2, 7)), ShapeError, r"must have shape \(7,\)"),
        ([0.5, 0.0, 0.9, 1.0, 0.1, 0.0, 0.0], QuaternionError, "unit quaternion"),
        ([0.5, 0.0, np.nan, 1.0, 0.0, 0.0, 0.0], NonFiniteError, "must be finite"),
        ("pose", ShapeError, "numeric array"),
    ],
)
def test_bad_poses_raise_vmp_errors(docking: DockingTask, value: object, error: type, message: str) -> None:
    target = docking.target_pose()
    with pytest.raises(error, match=message):
        docking.set_leader_pose(value)  # type: ignore[arg-type]
    with pytest.raises(error, match=message):
        check_pose("board pose", value)  # type: ignore[arg-type]
    np.testing.assert_array_equal(docking.target_pose(), target)  # nothing changed
    assert issubclass(error, VmpError)


def test_bad_task_configuration_raises_vmp_errors() -> None:
    reach = Scene.load("reach")
    with pytest.raises(SceneError, match="unknown arm 'middle'"):
        DockingTask(reach, arm="middle")
    with pytest.raises(SceneError, match="no mocap body 'wiping_board'"):
        BoardWipingTask(reach)
    with pytest.raises(QuaternionError, match="unit quaternion"):
        DockingTask(reach, target=[0.5, -0.3, 0.85, 2.0, 0.0, 0.0, 0.0])
    with pytest.raises(ConfigError, match="different arms"):
        BimanualTask(Scene.load("bimanual"), leader_arm="right")
    wiping = Scene.load("wiping")
    with pytest.raises(ConfigError, match="2-D PeriodicVMP"):
        BoardWipingTask(wiping, pattern="circle")  # type: ignore[arg-type]
    with pytest.raises(ShapeError, match=r"pattern center must have shape \(2,\)"):
        BoardWipingTask(wiping, center=[0.0, 0.0, 0.0])
    with pytest.raises(ConfigError, match="press must be finite and >= 0"):
        BoardWipingTask(wiping, press=-0.01)
    task = BoardWipingTask(wiping, pattern=wiping_pattern(1, amplitude=0.03))
    with pytest.raises(QuaternionError, match="board pose orientation must be a unit quaternion"):
        task.set_board_pose([0.7, -0.1, 0.85, 0.5, 0.0, 0.0, 0.0])
    with pytest.raises(ConfigError, match="seconds must be"):
        SimulationLoop(task, realtime=False).run_for(-1.0)
    with pytest.raises(ShapeError, match=r"hand pose must have shape \(7,\)"):
        docking_demo([0.0, 0.0, 0.0], [0.5, -0.3, 0.85, 1.0, 0.0, 0.0, 0.0])
    with pytest.raises(ConfigError, match="smoothing time constant"):
        PoseSmoother(-1.0)
