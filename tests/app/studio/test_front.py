"""The 3D front end on a real studio: scene and skill nodes, live drags, service events, correction.

No browser and no mocks: a real store, service and simulation, a real viser server on a free
port; the GUI's actions are driven through the FrontEnd's methods (what its callbacks call) or
by assigning GUI values, which runs viser's callbacks like a browser's change would.
"""

from __future__ import annotations

import threading
from pathlib import Path

import numpy as np
import pytest

from app.service import Studio
from app.service.views import SkillView
from app.skills import ViaPointRecord
from app.store import Store
from app.studio.drawing import PATH_HEIGHT
from app.studio.front import FrontEnd
from app.studio.gizmo_style import HAND_OFFSET

from .conftest import reach_demo, wait_until


def gizmo_names(front: FrontEnd) -> set[str]:
    return {handle.name for handle in front.trajectory.gizmos.values()}


def mean_at(front: FrontEnd, phase: float) -> np.ndarray:
    assert front.trajectory.mean is not None
    index = int(np.argmin(np.abs(front.trajectory.phase - phase)))
    return np.asarray(front.trajectory.mean.points[index], dtype=float)


def pose_at(front: FrontEnd, phase: float) -> np.ndarray:
    drawing = front.trajectory.drawing
    assert drawing is not None
    return drawing.values[drawing.index(phase)]


def test_draws_scene_skill_and_gizmos(front: FrontEnd, skill: SkillView) -> None:
    assert front.port > 0
    assert front.scene_view is not None and front.scene_view.n_frames > 0
    assert front.skill_id == skill.id
    assert front.skill_panel.dropdown.value == skill.name
    assert front.trajectory.mean is not None and front.trajectory.mean.name == "/skill/mean"
    assert np.asarray(front.trajectory.mean.points).shape == (101, 3)
    assert front.trajectory.band is not None and front.trajectory.band.name == "/skill/band"
    assert gizmo_names(front) == {"/skill/gizmos/start", "/skill/gizmos/goal"}
    start = front.trajectory.gizmos["start"]
    np.testing.assert_allclose(start.position, pose_at(front, 1.0)[:3], atol=1e-9)
    plot = front.skill_panel.plots.plot
    assert plot is not None
    assert [series["label"] for series in plot.series] == [
        "time (s)",
        *[label for n in "xyz" for label in (n, f"{n} +2σ", f"{n} -2σ")],
        "demo 1 x",
        "demo 1 y",
        "demo 1 z",
        "playback",
    ]
    assert len(plot.data) == 14  # x, 3 x (mean, +2σ, -2σ), the demonstration's x, y, z, the marker


def test_drag_update_redraws_the_mean_without_storing(
    studio: Studio, front: FrontEnd, skill: SkillView
) -> None:
    pose = pose_at(front, 0.5)
    target = pose[:3] + np.array([0.0, 0.04, 0.06])
    for k in range(5):
        front.on_drag(skill.id, 0.5, target + np.array([0.0, 0.002 * k, 0.0]), pose[3:], "update")
    np.testing.assert_allclose(mean_at(front, 0.5), target + np.array([0.0, 0.008, 0.0]), atol=1e-4)
    assert studio.skills.via_points(skill.id) == []
    assert len(front.drag_latencies) == 5 and all(0 < t < 1.0 for t in front.drag_latencies)
    assert gizmo_names(front) == {"/skill/gizmos/start", "/skill/gizmos/goal"}


def test_drag_end_stores_a_drag_via_point(studio: Studio, front: FrontEnd, skill: SkillView) -> None:
    pose = pose_at(front, 0.5)
    target = pose[:3] + np.array([0.0, 0.05, 0.05])
    front.on_drag(skill.id, 0.5, target, pose[3:], "update")
    stored = front.on_drag(skill.id, 0.5, target, pose[3:], "end")
    assert stored is not None
    (point,) = studio.skills.via_points(skill.id)
    assert point.source == "drag" and point.phase == 0.5
    np.testing.assert_allclose(point.position, target)
    assert gizmo_names(front) == {"/skill/gizmos/start", "/skill/gizmos/via_0", "/skill/gizmos/goal"}
    np.testing.assert_allclose(front.trajectory.gizmos["via_0"].position, target, atol=1e-9)
    np.testing.assert_allclose(mean_at(front, 0.5), target, atol=1e-4)
    assert [r.phase for r in front.via_panel.records] == [0.5]


def test_dragging_the_goal_stores_a_via_point_at_phase_0(
    studio: Studio, front: FrontEnd, skill: SkillView
) -> None:
    goal = pose_at(front, 0.0)
    target = goal[:3] + np.array([0.03, 0.0, 0.0])
    front.on_drag(skill.id, 0.0, target, goal[3:], "end")
    (point,) = studio.skills.via_points(skill.id)
    assert point.phase == 0.0 and point.source == "drag"
    assert point.orientation is None  # not turned: the orientation stays free
    np.testing.assert_allclose(mean_at(front, 0.0), target, atol=1e-4)
    np.testing.assert_allclose(front.trajectory.gizmos["goal"].position, target, atol=1e-9)
    turned = np.array([np.cos(0.1), 0.0, 0.0, np.sin(0.1)])  # 0.2 rad about z
    front.on_drag(skill.id, 0.0, target, turned, "end")
    (point,) = studio.skills.via_points(skill.id)
    np.testing.assert_allclose(point.orientation, turned, atol=1e-9)
    np.testing.assert_allclose(front.trajectory.gizmos["goal"].wxyz, turned, atol=1e-6)


def test_service_changes_show_up_and_undo_removes_them(
    studio: Studio, front: FrontEnd, skill: SkillView
) -> None:
    panel = front.via_panel

    def buttons() -> tuple[bool, bool]:  # (Undo, Redo) enabled
        return not panel.undo.disabled, not panel.redo.disabled

    assert buttons() == (False, False)  # nothing to undo or redo: both greyed out
    pose = pose_at(front, 0.3)
    position = tuple(pose[:3] + np.array([0.0, 0.0, 0.04]))
    studio.skills.add_via_point(skill.id, ViaPointRecord(0.3, position, source="api"))  # as REST would
    assert "/skill/gizmos/via_0" in gizmo_names(front)
    np.testing.assert_allclose(front.trajectory.gizmos["via_0"].position, position, atol=1e-9)
    assert panel.selected is not None and panel.selected.phase == 0.3
    assert buttons() == (True, False)
    front.undo()
    assert gizmo_names(front) == {"/skill/gizmos/start", "/skill/gizmos/goal"}
    assert studio.skills.via_points(skill.id) == []
    assert buttons() == (False, True)
    front.redo()
    assert "/skill/gizmos/via_0" in gizmo_names(front)
    assert buttons() == (True, False)


def test_via_point_panel_edits_through_the_service(studio: Studio, front: FrontEnd, skill: SkillView) -> None:
    front.add_via_point(0.4)
    (point,) = studio.skills.via_points(skill.id)
    np.testing.assert_allclose(point.position, pose_at(front, 0.4)[:3], atol=1e-6)
    front.via_panel.tolerance.value = 0.02  # like a browser edit: runs the callback on the worker
    assert front.worker.wait_idle()
    assert studio.skills.via_points(skill.id)[0].position_sigma == pytest.approx(0.02)
    front.via_panel.phase.value = 0.6
    assert front.worker.wait_idle()
    assert [r.phase for r in studio.skills.via_points(skill.id)] == [pytest.approx(0.6)]
    assert front.via_panel.selected is not None and front.via_panel.selected.phase == pytest.approx(0.6)
    front.via_panel.delete.value = True  # a click
    assert front.worker.wait_idle()
    assert studio.skills.via_points(skill.id) == []


def test_errors_become_notifications(front: FrontEnd) -> None:
    assert front.notifier.guard(front.accept) is None  # not holding
    title, body, level = front.notifier.history[-1]
    assert (title, level) == ("Error", "error") and "holding" in body
    front.via_panel.undo.value = True  # a click on "Undo" with nothing to undo
    assert front.worker.wait_idle()
    assert front.notifier.history[-1][:2] == ("Error", "nothing to undo")


def test_stop_correct_and_accept(studio: Studio, front: FrontEnd, skill: SkillView) -> None:
    front.play()
    pose = front.stop_and_correct()
    assert studio.simulation().state().state == "holding"
    assert front.correction.visible
    np.testing.assert_allclose(front.correction.gizmo.position, pose[:3] + HAND_OFFSET, atol=1e-9)
    target = pose[:3] + np.array([0.0, 0.0, 0.03])
    front.correct(target, pose[3:])
    wait_until(
        lambda: np.linalg.norm(studio.simulation().hand_pose()[:3] - target) < 0.01, message="hand moved"
    )
    view = front.accept()
    assert view.source == "correction"
    assert [p.source for p in studio.skills.via_points(skill.id)] == ["correction"]
    assert not front.correction.visible
    assert front.notifier.history[-1][0] == "Correction accepted"
    front.resume()
    assert studio.simulation().state().state == "playing"


def test_teach_by_dragging(studio: Studio, front: FrontEnd, skill: SkillView) -> None:
    pose = front.record_demo()
    assert front.correction.visible and studio.simulation().state().recording
    for k in range(5):
        front.correct(pose[:3] + np.array([0.01 * k, 0.0, 0.0]), pose[3:])
        now = studio.simulation().state().time
        wait_until(lambda now=now: studio.simulation().state().time > now + 0.03)  # a snapshot later
    wait_until(lambda: len(studio.simulation().recorded_path()) >= 2, message="samples recorded")
    taught = front.stop_recording()
    assert taught.demonstration.summary.source == "teach" and not front.correction.visible
    assert front.fit_from_demos().n_demonstrations == 2


def test_gui_selects_skills_and_buttons_run_commands(
    studio: Studio, front: FrontEnd, skill: SkillView
) -> None:
    other = studio.skills.create("second", {"kind": "taskspace"}, scene="reach", arm="right")
    assert "second" in front.skill_panel.dropdown.options  # the "skills" event
    front.skill_panel.dropdown.value = "second"  # not fitted: drawn empty, the simulation keeps its skill
    assert front.worker.wait_idle()
    assert front.skill_id == other.id and front.trajectory.mean is None
    assert "is not fitted yet" in front.skill_panel.info.content
    assert studio.simulation().skill_id == skill.id
    front.skill_panel.dropdown.value = skill.name
    assert front.worker.wait_idle()
    assert studio.simulation().skill_id == skill.id and front.trajectory.mean is not None
    front.playback.buttons["Play"].value = True
    assert front.worker.wait_idle()
    assert studio.simulation().state().state in ("playing", "finished")
    front.skill_panel.samples.value = True
    assert front.worker.wait_idle()
    assert len(front.trajectory.samples) == 5


def test_stop_leaves_no_thread(studio: Studio, skill: SkillView, threads_before: set[str]) -> None:
    front = FrontEnd(studio, port=0)
    assert any(t.name == "vmp-front-worker" for t in threading.enumerate())
    front.stop()
    front.stop()  # idempotent
    wait_until(
        lambda: {t.name for t in threading.enumerate()} <= threads_before,
        message=f"threads ended (before: {sorted(threads_before)})",
    )
    studio.skills.add_via_point(skill.id, ViaPointRecord(0.5, (0.6, -0.2, 1.0), source="api"))
    assert front.trajectory.gizmos.keys() == {"start", "goal"}  # a stopped front end ignores events


def test_position_skill_path_and_gizmos_lie_at_the_hand_height(studio: Studio, front: FrontEnd) -> None:
    view = studio.skills.create(
        "path", {"kind": "position", "n_dims": 2, "n_kernels": 10, "elementary": "linear"}, scene="hit_ball"
    )
    t = np.linspace(0.0, 1.8, 50)
    path = np.column_stack([0.45 + 0.15 * t / 1.8, -0.25 + 0.05 * np.sin(np.pi * t / 1.8)])
    studio.skills.add_demonstrations(view.id, [("hit", t, path)])
    studio.skills.fit(view.id)
    front.select_skill(view.id)
    assert front.scene_view is not None and front.scene_view.nbody == studio.simulation().scene.model.nbody
    assert studio.simulation().scene_name == "hit_ball"
    points = np.asarray(front.trajectory.mean.points)  # type: ignore[union-attr]
    np.testing.assert_allclose(points[:, 2], PATH_HEIGHT, atol=1e-6)
    np.testing.assert_allclose(points[0, :2], path[0], atol=2e-3)
    goal = front.trajectory.gizmos["goal"]
    front.on_drag(view.id, 0.0, np.asarray(goal.position) + np.array([0.0, 0.05, 0.0]), goal.wxyz, "end")
    (point,) = studio.skills.via_points(view.id)
    assert len(point.position) == 2 and point.orientation is None
    assert not front.generalize.folder.visible


def test_gizmo_events_go_through_the_worker_in_order(
    studio: Studio, front: FrontEnd, skill: SkillView
) -> None:
    start = pose_at(front, 1.0)
    for k in range(20):  # what the gizmo's callback hands on from viser's event loop
        front.gizmo_event("start", "update", start[:3] + np.array([0.0, 0.0, 0.001 * k]), start[3:])
    front.gizmo_event("start", "end", start[:3] + np.array([0.0, 0.0, 0.02]), start[3:])
    assert front.worker.wait_idle()
    (point,) = studio.skills.via_points(skill.id)
    assert point.phase == 1.0 and point.source == "drag"
    np.testing.assert_allclose(point.position, start[:3] + np.array([0.0, 0.0, 0.02]))
    assert 1 <= len(front.drag_latencies) <= 20  # bursts coalesce


def test_snapshots_move_the_robot_and_update_the_readout(
    studio: Studio, front: FrontEnd, skill: SkillView
) -> None:
    assert front.scene_view is not None
    frames = front.scene_view.frames
    before = {body: np.array(handle.position) for body, handle in frames.items()}
    front.play()
    wait_until(
        lambda: any(np.linalg.norm(np.array(h.position) - before[b]) > 1e-3 for b, h in frames.items()),
        message="a body frame moved",
    )
    wait_until(
        lambda: "playing" in front.playback.readout.content or "finished" in front.playback.readout.content
    )


def test_selection_and_notifications_from_the_service(studio: Studio, front: FrontEnd) -> None:
    other = studio.skills.create("other", {"kind": "taskspace"}, scene="reach", arm="right")
    t, poses = reach_demo()
    studio.skills.add_demonstrations(other.id, [("demo", t, poses[::-1])])
    studio.skills.fit(other.id)
    studio.select(other.id)  # as REST would
    assert front.skill_id == other.id and front.skill_panel.dropdown.value == "other"
    np.testing.assert_allclose(mean_at(front, 1.0), poses[-1, :3], atol=5e-3)
    path = studio.skills.create("path", {"kind": "position", "n_dims": 2, "n_kernels": 4})
    line = np.linspace(0.0, 1.0, 20)
    studio.skills.add_demonstrations(path.id, [("line", line, np.column_stack([line, line]))])
    studio.skills.fit(path.id)
    generalizer = studio.generalizers.create("g", path.id, "kernel_regression", ["q"])
    job = studio.generalizers.train(generalizer.id, [[0.0], [1.0]], np.zeros((2, 8)))
    wait_until(lambda: studio.job(job.id).status == "done", message="training done")
    wait_until(
        lambda: front.notifier.history[-1][0] == "Training done", message="the training's notification"
    )
    studio.skills.delete(other.id)
    assert front.skill_id is None and front.trajectory.mean is None
    assert "other" not in front.skill_panel.dropdown.options


def test_runs_without_a_simulation(tmp_path: Path) -> None:
    store = Store(tmp_path / "n.db")
    studio = Studio(store, simulate=False)
    front = FrontEnd(studio, port=0)
    try:
        view = studio.skills.create("reach", {"kind": "taskspace"}, scene="reach", arm="right")
        t, poses = reach_demo()
        studio.skills.add_demonstrations(view.id, [("demo", t, poses)])
        studio.skills.fit(view.id)
        front.show_skill(view.id)
        assert front.scene_view is None and front.trajectory.mean is not None
        assert front.notifier.guard(front.play) is None
        assert front.notifier.history[-1][:2] == ("Error", "this studio runs without a simulation")
    finally:
        front.stop()
        studio.close()
        store.close()
