"""Compliant wiping (sec. 5.2) as a chapter-5 task of the live simulation.

The force predictive model trains in the background: the task starts at once on stiff normal
wiping (readout ``model_ready`` 0) and adapts once the model is attached (``model_ready`` 1).
"""

from __future__ import annotations

import json

import numpy as np
import pytest

from app.service.simulation import Simulation
from app.sim.live_tasks import LIVE_TASKS
from app.sim.loop import SimulationLoop
from app.sim.scene import Scene
from app.sim.wiping import live as compliant_task
from app.sim.wiping.live import CompliantWipingTask
from tests.support.waiting import wait_for


@pytest.fixture
def sim():
    simulation = Simulation("reach", realtime=False)
    yield simulation
    simulation.close()


def readout(sim: Simulation) -> dict[str, float]:
    return dict(sim.state().readout)


def test_start_answers_before_the_model_is_trained(sim, monkeypatch):
    monkeypatch.setattr(compliant_task, "_trainings", {})  # a fresh process: nothing trained yet
    sim.start_task("compliant-wiping")
    assert compliant_task._trainings[0].ready() is None  # returned while the models still train
    first = readout(sim)
    assert first["model_ready"] == 0.0 and first["threshold"] == 0.0
    wait_for(lambda: sim.state().state == "wiping")  # after the stiff approach, on the fallback
    ready = wait_for(lambda: (r := readout(sim))["model_ready"] == 1.0 and r, timeout=120)
    assert ready["threshold"] < 0.0  # a calibrated log-probability threshold
    sim.stop_task()


def test_compliant_wiping_task_presses_then_yields_to_a_push(sim):
    assert LIVE_TASKS["compliant-wiping"].build is CompliantWipingTask
    compliant_task.force_model_training(0).wait(120)
    sim.start_task("compliant-wiping")
    state = sim.state()
    assert state.task == "compliant-wiping" and sim.scene_name == "wiping"

    wait_for(lambda: sim.state().time >= 3.0)
    forces, stiffness, abnormal = [], [], []
    sim.on_snapshot(
        lambda s: (
            forces.append(s.status.readout["normal_force"]),
            stiffness.append(s.status.readout["stiffness"]),
            abnormal.append(s.status.readout["abnormal_score"]),
        )
    )
    wait_for(lambda: len(forces) >= 30)  # one second of snapshots
    assert readout(sim)["model_ready"] == 1.0
    assert min(stiffness) > 0.95
    assert abs(np.mean(forces) - 8.0) < 1.5
    assert sim.state().state == "wiping"
    before = float(np.mean(abnormal))

    pushed = sim.state().time
    sim.push("right_forearm", [0.0, 0.0, -60.0], 2.0)
    wait_for(lambda: readout(sim)["stiffness"] < 0.5)
    state = sim.state()
    assert state.time < pushed + 2.5  # during the push (or just after it)
    assert state.readout["abnormal_score"] < before
    assert state.readout["abnormal_score"] < state.readout["threshold"]
    assert state.readout["mode"] == 1.0
    json.dumps(dict(state.readout), allow_nan=False)
    assert state.leader_pose is not None and len(state.leader_pose) == 7
    sim.stop_task()


def test_the_board_is_the_leader_and_the_log_is_bounded(monkeypatch):
    monkeypatch.setattr(compliant_task, "LOG_LIMIT", 50)  # a short run fills the log twice
    task = CompliantWipingTask(Scene.load("wiping"))
    loop = SimulationLoop(task, realtime=False)
    loop.run_for(0.05)
    pose = np.array(task.status().leader_pose)
    moved = pose.copy()
    moved[:3] += [0.0, 0.02, 0.0]
    task.set_leader_pose(moved)
    loop.run_for(0.01)
    status = task.status()
    assert np.allclose(status.leader_pose, moved)
    json.dumps(dict(status.readout), allow_nan=False)
    assert set(status.readout) >= {"stiffness", "abnormal_score", "score", "normal_force", "target_force"}
    loop.run_for(compliant_task.APPROACH + 2.2 * 50 * task.control_dt)
    assert 50 <= len(task.wiping.log) <= 100  # trimmed
