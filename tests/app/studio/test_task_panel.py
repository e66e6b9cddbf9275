"""The chapter-5 task panel: start a task from the GUI, drag its leader, push the arm."""

from __future__ import annotations

from dataclasses import replace
from types import SimpleNamespace

import numpy as np

from app.sim.grip import PERSON_FORCE, PERSON_REACH
from app.sim.loop import Snapshot
from tests.support.waiting import wait_for


def test_docking_from_the_panel_follows_the_dragged_leader_and_the_push_tool_pushes(front):
    studio, panel = front.studio, front.tasks
    panel.dropdown.value = "docking"
    panel._start()
    assert studio.simulation().task_name == "docking" and panel.leader.visible and panel.push.visible
    target = np.array([*panel.leader.position, *panel.leader.wxyz])
    moved = target[:3] + np.array([0.0, -0.04, 0.02])
    panel.leader.position = tuple(moved)
    panel._on_leader(SimpleNamespace(target=panel.leader, phase="update"))
    wait_for(
        lambda: np.allclose(studio.simulation().state().leader_pose[:3], moved, atol=1e-3)
    )  # smoothed target
    body = studio.simulation().gripped_body()
    anchor = panel._anchor.copy()
    panel.push.position = tuple(anchor + np.array([0.0, 0.0, 0.3]))  # three times the reach
    panel._on_push(SimpleNamespace(target=panel.push, phase="update"))
    np.testing.assert_allclose(
        panel.push.position, anchor + np.array([0.0, 0.0, PERSON_REACH])
    )  # the tool stops
    xfrc = studio.simulation().scene.data.xfrc_applied
    wait_for(lambda: xfrc[body, 2] > 1.0)  # pulled up, towards the tool
    assert np.linalg.norm(xfrc[body, :3]) <= PERSON_FORCE + 1e-9
    panel._on_push(SimpleNamespace(target=panel.push, phase="end"))
    wait_for(lambda: not np.any(xfrc[body]))
    panel._stop()
    assert studio.simulation().task_name is None and not panel.leader.visible


def test_a_leader_via_point_from_the_panel_moves_only_the_leader_skill(front):
    studio, panel = front.studio, front.tasks
    panel.dropdown.value = "bimanual"
    panel._start()
    seen: list[tuple[float, np.ndarray]] = []
    studio.simulation().on_snapshot(lambda s: seen.append((s.status.phase, s.status.leader_pose)))
    start = np.array(studio.simulation().state().leader_pose[:3])
    lifted = start + 0.5 * np.array([0.05, 0.0, -0.08]) + [0.0, 0.0, 0.06]  # carrying at x = 0.5, 6 cm up
    panel.leader.position = tuple(lifted)
    panel.via_phase.value = 0.5
    panel.add_leader_via_point()
    wait_for(lambda: any(phase < 0.5 for phase, _ in seen), timeout=60)
    phase, leader = min(seen, key=lambda item: abs(item[0] - 0.5))
    assert abs(phase - 0.5) < 0.02 and np.linalg.norm(leader[:3] - lifted) < 0.005
    panel._stop()


def test_after_a_push_the_tool_is_put_back_on_the_hand_at_the_next_stage_change(front):
    """Stages that change while the tool is dragged still count: back to the stage before the
    push (compliant and recovering both began during the drag), the tool moves onto the hand."""
    studio, panel = front.studio, front.tasks
    panel.dropdown.value = "docking"
    panel._start()
    sim = studio.simulation()
    body = sim.gripped_body()
    latest = wait_for(sim.latest)
    before = latest.status.stage

    def snapshot(stage: str, hand_shift: float) -> Snapshot:
        poses = latest.body_poses.copy()
        poses[body, :3] += [0.0, hand_shift, 0.0]
        return replace(latest, status=replace(latest.status, stage=stage), body_poses=poses)

    panel._on_push(SimpleNamespace(target=panel.push, phase="update"))  # the person grips the tool
    for stage in ("compliant", "recovering"):
        panel.show_state(snapshot(stage, 0.05))
    held = np.array(panel.push.position)  # a copy: the handle keeps its own array
    panel._on_push(SimpleNamespace(target=panel.push, phase="end"))
    back = snapshot(before, 0.10)  # the hand has wiped on by 10 cm meanwhile
    panel.show_state(back)
    np.testing.assert_allclose(panel.push.position, back.body_poses[body, :3], atol=1e-12)
    assert not np.allclose(panel.push.position, held)
    panel._stop()
