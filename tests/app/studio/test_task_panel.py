"""The chapter-5 task panel: start a task from the GUI, drag its leader, push the arm."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np

from app.studio.task_panel import PUSH_BODY
from tests.support.waiting import wait_for


def test_docking_from_the_panel_follows_the_dragged_leader_and_the_push_tool_pushes(front):
    studio, panel = front.studio, front.tasks
    panel.dropdown.value = "docking"
    panel._start()
    assert studio.sim.task_name == "docking" and panel.leader.visible and panel.push.visible
    target = np.array([*panel.leader.position, *panel.leader.wxyz])
    moved = target[:3] + np.array([0.0, -0.04, 0.02])
    panel.leader.position = tuple(moved)
    panel._on_leader(SimpleNamespace(target=panel.leader, phase="update"))
    wait_for(lambda: np.allclose(studio.sim.task().target_pose()[:3], moved))
    body = studio.sim.scene.model.body(PUSH_BODY).id
    panel.push.position = tuple(panel._anchor + np.array([0.0, 0.0, 0.1]))
    panel._on_push(SimpleNamespace(target=panel.push, phase="update"))
    wait_for(lambda: np.allclose(studio.sim.scene.data.xfrc_applied[body, :3], [0.0, 0.0, 30.0]))
    panel._on_push(SimpleNamespace(target=panel.push, phase="end"))
    wait_for(lambda: not np.any(studio.sim.scene.data.xfrc_applied[body]))
    panel._stop()
    assert studio.sim.task_name is None and not panel.leader.visible


def test_a_leader_via_point_from_the_panel_moves_only_the_leader_skill(front):
    studio, panel = front.studio, front.tasks
    panel.dropdown.value = "bimanual"
    panel._start()
    task = studio.sim.task()
    lifted = task.skill.mean([0.5])[0, :3] + np.array([0.0, 0.0, 0.06])
    panel.leader.position = tuple(lifted)
    panel.via_phase.value = 0.5
    panel.add_leader_via_point()
    assert np.allclose(task.skill.mean([0.5])[0, :3], lifted, atol=1e-9)
    panel._stop()
