"""Compliant wiping (sec. 5.2) as a chapter-5 task of the live simulation."""

from __future__ import annotations

import json
import time

import numpy as np
import pytest

from app.service.simulation import TASKS, Simulation
from app.sim.compliant_task import CompliantWipingTask
from app.sim.task_loop import jsonable
from tests.support.waiting import wait_for


@pytest.fixture
def sim():
    simulation = Simulation("reach", realtime=False)
    yield simulation
    simulation.close()


def test_compliant_wiping_task_presses_then_yields_to_a_push(sim):
    assert TASKS["compliant-wiping"] is CompliantWipingTask
    state = sim.start_task("compliant-wiping")
    json.dumps(state)
    assert state["task"] == "compliant-wiping" and sim.scene_name == "wiping"
    task = sim.task()
    assert task.log_limit is not None and task.wiping.log_limit == task.log_limit

    wait_for(lambda: task.state().time >= 3.0)
    forces, stiffness, abnormal = [], [], []
    end = time.monotonic() + 10.0
    while task.state().time < 4.0 and time.monotonic() < end:
        details = task.state().details
        forces.append(details["normal_force"])
        stiffness.append(details["stiffness"])
        abnormal.append(details["abnormal_score"])
        time.sleep(0.005)
    assert min(stiffness) > 0.95
    assert abs(np.mean(forces) - 8.0) < 1.5
    assert task.state().stage == "wiping"
    before = float(np.mean(abnormal))

    pushed = task.state().time
    sim.push("right_forearm", [0.0, 0.0, -60.0], 2.0)
    wait_for(lambda: task.state().details["stiffness"] < 0.5)
    state = task.state()
    assert state.time < pushed + 2.5  # during the push (or just after it)
    assert state.details["abnormal_score"] < before
    assert state.details["abnormal_score"] < state.details["threshold"]
    assert state.details["mode"] == 1.0

    snapshot = sim.state()
    text = json.dumps(snapshot, allow_nan=False)
    assert "stiffness" in text
    assert len(jsonable(task.state())["leader_pose"]) == 7
    assert len(task.wiping.log) <= 2 * task.log_limit
    sim.stop_task()


def test_the_board_is_the_leader():
    from app.sim.scene import Scene

    task = CompliantWipingTask(Scene.load("wiping"))  # the model is cached: quick
    for _ in range(5):
        task.step()
    pose = np.array(task.state().leader_pose)
    moved = pose.copy()
    moved[:3] += [0.0, 0.02, 0.0]
    task.set_leader_pose(moved)
    task.step()
    assert np.allclose(task.state().leader_pose, moved)
    state = jsonable(task.state())
    json.dumps(state, allow_nan=False)
    assert set(state["details"]) >= {"stiffness", "abnormal_score", "score", "normal_force", "target_force"}
