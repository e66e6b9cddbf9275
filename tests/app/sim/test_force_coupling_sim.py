"""Force coupling c(s) (thesis eq. 5.6-5.9) in the MuJoCo wiping sim, on a board tilted under the pattern.

The stroke and the controller assume the board's plane (the mocap body's frame); the board's
surface geom is tilted 4 degrees about the body's y axis, so the surface rises and falls by
about +-5 mm over the 7 cm stroke: the force PID alone, always one step behind, shows a
periodic force error. With the coupling the commanded depth is c(s) + u and c learns the
executed depth over the stroke's board (x, y).

Measured (MuJoCo, seed 0, F_d = 8 N, normal mode, no predictive model, approach 0.5 s; RMS of
F_n - F_d per 2 s period, the first one includes landing from 1 cm above the board):
    PID alone:     2.20, 1.14, 1.14, 1.13, 1.14, 1.14 N
    with coupling: 1.76, 0.29, 0.27, 0.28, 0.28, 0.30 N
The learned c(s) has the board's slope: 0.071 along board x (tan 4 degrees = 0.070), 0.020 along y.
"""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from app.sim.scene import Scene
from app.sim.wiping import CompliantWiping, WipingLog
from app.sim.wiping.board import BOARD_GEOM
from app.sim.wiping.pattern import WipingPattern
from vmp import quaternion as quat
from vmp.control import ForceCoupling

TARGET = 8.0  # [N]
TILT = np.radians(4.0)  # the surface's tilt about the board frame's y axis [rad]
N_PERIODS = 6


@pytest.fixture(scope="module")
def pattern() -> WipingPattern:
    return WipingPattern.learn(0)


def tilted_scene() -> Scene:
    """The wiping scene with the board's surface tilted about its body's y axis (the pose the pattern assumes)."""
    scene = Scene.load("wiping")
    model = scene.model
    geom = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, BOARD_GEOM)
    model.geom_quat[geom] = quat.exp([0.0, TILT, 0.0])
    model.geom_sameframe[geom] = 0  # else MuJoCo copies the body's frame and ignores geom_quat
    return scene


def wipe(pattern: WipingPattern, coupling: ForceCoupling | None) -> tuple[np.ndarray, WipingLog]:
    """(N_PERIODS,) RMS normal-force error [N] per stroke period, and the log."""
    wiping = CompliantWiping(tilted_scene(), pattern, target_force=TARGET, approach=0.5, coupling=coupling)
    log = wiping.run(N_PERIODS * pattern.period)
    steps = round(pattern.period / wiping.dt)
    error = (log.array("normal_force") - TARGET)[: N_PERIODS * steps].reshape(N_PERIODS, steps)
    return np.sqrt(np.mean(error**2, axis=1)), log


@pytest.fixture(scope="module")
def runs(pattern: WipingPattern) -> dict[str, tuple[np.ndarray, WipingLog]]:
    coupling = ForceCoupling(low=(-0.1, -0.1), high=(0.1, 0.1), n_per_axis=11)
    return {"pid": wipe(pattern, None), "coupled": wipe(pattern, coupling)}


def test_the_pid_alone_leaves_a_periodic_force_error(runs: dict[str, tuple[np.ndarray, WipingLog]]) -> None:
    rms, _ = runs["pid"]
    print("PID alone, RMS per period [N]:", np.round(rms, 3))
    assert np.all(rms[1:] > 0.9)  # measured 1.13-1.14 N (0.65-0.7 N on the untilted board)
    assert rms[1:] == pytest.approx(rms[1], rel=0.1)  # the controller's own level, every period


def test_coupling_reduces_the_force_error_over_the_periods(
    runs: dict[str, tuple[np.ndarray, WipingLog]],
) -> None:
    coupled, log = runs["coupled"]
    uncoupled, _ = runs["pid"]
    print("with coupling, RMS per period [N]:", np.round(coupled, 3))
    assert coupled[-1] < 0.4 * coupled[0]  # measured 0.17
    assert np.all(coupled[1:] < 0.6 * uncoupled[1:])  # measured 0.23-0.27
    assert coupled[-1] < 0.5 * uncoupled[-1]
    last = log.between(log.records[-1].time - 2.0, np.inf)
    assert np.mean(last.array("normal_force")) == pytest.approx(TARGET, abs=0.2)


def test_the_learned_offset_has_the_boards_slope(runs: dict[str, tuple[np.ndarray, WipingLog]]) -> None:
    _, log = runs["coupled"]
    last = log.between(log.records[-1].time - 2.0, np.inf)
    s, c = last.array("desired")[:, :2], last.array("coupling")
    design = np.column_stack([s, np.ones(len(s))])
    slope = np.linalg.lstsq(design, c, rcond=None)[0][:2]
    print("slope of c(s) over the last period:", np.round(slope, 4), "tan(tilt):", round(np.tan(TILT), 4))
    assert slope[0] == pytest.approx(np.tan(TILT), rel=0.2)  # measured 0.0709
    assert abs(slope[1]) < 0.5 * np.tan(TILT)  # measured 0.020
