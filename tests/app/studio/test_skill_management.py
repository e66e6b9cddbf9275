"""The 3D studio's skill management without a browser: the panels' controls set as a browser
would, the stored state checked through the service."""

from __future__ import annotations

import csv
import importlib.util
import io
from pathlib import Path

import numpy as np
import pytest

from app.seed import EXAMPLE_SKILLS
from app.service import Studio
from app.service.views import DemonstrationData, DemonstrationView, SkillView, Trajectory
from app.skills import ViaPointRecord
from app.store import Store
from app.studio.front import FrontEnd
from app.studio.plot_panel import angles, marker_values, plot_data

from .conftest import reach_demo, wait_until


def click(front: FrontEnd, button) -> None:
    """What a browser click does: set the button's value, then wait for the worker."""
    button.value = True
    assert front.worker.wait_idle()


def test_add_via_point_is_labelled_button(studio: Studio, front: FrontEnd, skill: SkillView) -> None:
    click(front, front.via_panel.add)
    assert [(p.phase, p.source) for p in studio.skills.via_points(skill.id)] == [(0.5, "button")]


def test_create_rename_duplicate_from_the_panel(studio: Studio, front: FrontEnd, skill: SkillView) -> None:
    manage = front.skill_panel.manage
    manage.name.value = "wave"
    manage.kind.value = "position"
    assert not manage.n_dims.disabled
    manage.n_dims.value = 2
    manage.elementary.value = "linear"
    manage.n_kernels.value = 12
    manage.duration.value = 1.5
    click(front, manage.create)
    created = next(s for s in studio.skills.all() if s.name == "wave")
    assert (created.kind, created.fitted, created.config.n_dims, created.config.n_kernels) == (
        "position",
        False,
        2,
        12,
    )
    assert (created.config.elementary, created.config.duration) == ("linear", 1.5)
    assert front.skill_id == created.id and front.skill_panel.dropdown.value == "wave"
    assert studio.simulation().skill_id == skill.id  # unfitted: the simulation keeps its skill

    manage.new_name.value = "wave 2"
    click(front, manage.rename)
    assert studio.skills.get(created.id).name == "wave 2"
    manage.new_name.value = "wave 3"
    click(front, manage.duplicate)
    assert sorted(s.name for s in studio.skills.all()) == ["reach", "wave 2", "wave 3"]
    assert front.skill_panel.dropdown.value == "wave 3"

    manage.new_name.value = "reach"  # taken: an error notification, nothing changes
    click(front, manage.rename)
    assert (
        front.notifier.history[-1][0] == "Error" and "'reach' exists already" in front.notifier.history[-1][1]
    )
    assert sorted(s.name for s in studio.skills.all()) == ["reach", "wave 2", "wave 3"]


def test_a_taskspace_skill_has_three_dimensions(front: FrontEnd) -> None:
    manage = front.skill_panel.manage
    manage.kind.value = "position"
    manage.n_dims.value = 5
    manage.kind.value = "taskspace"
    assert manage.n_dims.value == 3 and manage.n_dims.disabled


def test_a_skill_created_unfitted_goes_to_the_simulation_once_fitted(
    studio: Studio, front: FrontEnd, skill: SkillView
) -> None:
    created = front.create_skill("new reach", {"kind": "taskspace"})
    assert (created.scene, created.arm) == ("reach", "right")  # where it is taught: the loaded scene
    t, poses = reach_demo()
    studio.skills.add_demonstrations(created.id, [("a", t, poses)])
    assert studio.simulation().skill_id == skill.id
    front.fit_from_demos()
    assert front.worker.wait_idle()
    assert studio.simulation().skill_id == created.id


def test_demonstrations_are_listed_drawn_excluded_and_deleted(
    studio: Studio, front: FrontEnd, skill: SkillView
) -> None:
    t, poses = reach_demo()
    higher = poses.copy()
    higher[:, 2] += 0.05
    studio.skills.add_demonstrations(skill.id, [("higher", t[::2], higher[::2])])
    panel = front.skill_panel.demos
    first, second = studio.skills.demonstrations(skill.id)
    assert panel.dropdown.options == (
        "1: demo · 100 samples · 2.00 s · api",
        "2: higher · 50 samples · 1.98 s · api",
    )
    panel.draw.value = "all"
    assert front.worker.wait_idle()
    assert {h.name for h, _ in panel.lines.values()} == {
        f"/demos/demo_{first.id}",
        f"/demos/demo_{second.id}",
    }
    drawn = panel.lines[second.id][0]
    np.testing.assert_allclose(drawn.points[:, 0], higher[::2][:-1, :3], atol=1e-6)  # float32 segments

    panel.dropdown.value = panel.dropdown.options[1]
    assert front.worker.wait_idle()
    panel.use.value = False
    assert front.worker.wait_idle()
    assert [d.excluded for d in studio.skills.demonstrations(skill.id)] == [False, True]
    assert panel.dropdown.value == "2: higher · 50 samples · 1.98 s · api · excluded"
    assert panel.lines[second.id][1] == (150, 150, 150)

    panel.draw.value = "selected"
    assert front.worker.wait_idle()
    assert set(panel.lines) == {second.id}
    click(front, panel.delete)
    assert [d.id for d in studio.skills.demonstrations(skill.id)] == [first.id]
    assert set(panel.lines) == {first.id}  # the selection moves to the one left
    panel.draw.value = "none"
    assert front.worker.wait_idle()
    assert panel.lines == {}


def test_undo_after_fit_from_demos_restores_the_skill(
    studio: Studio, front: FrontEnd, skill: SkillView
) -> None:
    t, poses = reach_demo()
    higher = poses.copy()
    higher[:, 2] += 0.05
    studio.skills.add_demonstrations(skill.id, [("higher", t, higher)])
    before = (studio.skills.model(skill.id).to_dict(), studio.skills.via_points(skill.id))
    front.fit_from_demos()
    assert studio.skills.model(skill.id).to_dict() != before[0]
    click(front, front.via_panel.undo)
    assert (studio.skills.model(skill.id).to_dict(), studio.skills.via_points(skill.id)) == before
    assert front.worker.wait_idle()
    np.testing.assert_allclose(
        front.trajectory.mean.points, studio.skills.generate(skill.id, 101).mean[:, :3], atol=1e-6
    )


class Downloads:
    """Stands in for a browser's viser client: keeps the files sent to it."""

    def __init__(self) -> None:
        self.files: list[tuple[str, bytes]] = []

    def send_file_download(self, filename: str, content: bytes, save_immediately: bool = False) -> None:
        self.files.append((filename, content))


def test_download_sends_the_services_mean(studio: Studio, front: FrontEnd, skill: SkillView) -> None:
    browser = Downloads()
    front.download_trajectory(browser, "csv")  # type: ignore[arg-type]
    ((name, content),) = browser.files
    rows = list(csv.reader(io.StringIO(content.decode())))
    assert name == "reach.csv" and rows[0][:9] == ["phase", "time", "x", "y", "z", "qw", "qx", "qy", "qz"]
    table = np.array(rows[1:], dtype=float)
    np.testing.assert_array_equal(table[:, 2:9], studio.skills.generate(skill.id, 101).mean)


def test_the_plot_marker_follows_the_playback(studio: Studio, front: FrontEnd, skill: SkillView) -> None:
    plots = front.skill_panel.plots
    assert plots.data is not None and plots.plot is not None
    studio.simulation().seek(0.25)

    def marked_phase() -> float | None:
        plot, data = plots.plot, plots.data
        if plot is None or data is None or len(plot.data) != len(data.curves) + 2:
            return None
        marker = np.asarray(plot.data[-1])
        return float(data.phases[int(np.argmax(marker))]) if marker.sum() == 1.0 else None

    wait_until(lambda: marked_phase() == pytest.approx(0.25, abs=0.003), message="the marker at phase 0.25")


def trajectory_of(kind: str, n: int = 5) -> Trajectory:
    phase = np.linspace(1.0, 0.0, n)
    quaternion = np.tile([1.0, 0.0, 0.0, 0.0], (n, 1))
    mean = (
        np.column_stack([phase, 2 * phase, 3 * phase, quaternion]) if kind == "taskspace" else phase[:, None]
    )
    width = 6 if kind == "taskspace" else 1
    return Trajectory(
        kind=kind,
        phase=phase,
        time=2.0 * (1.0 - phase),
        mean=mean,
        std=np.full((n, width), 0.1),
        samples=np.zeros((0, n, mean.shape[1])),
        velocity=np.ones((n, width)),
    )


def test_plot_data_draws_the_band_at_two_sigma_and_the_phase_axis_descending() -> None:
    data = plot_data(trajectory_of("taskspace"), [], "mean", "phase", 2.0)
    assert data.descending and list(data.x) == [0.0, 0.25, 0.5, 0.75, 1.0]
    x, upper, lower = data.curves[:3]
    np.testing.assert_allclose(upper.values - x.values, 0.2)
    np.testing.assert_allclose(x.values - lower.values, 0.2)
    assert data.bands == ((1, 2), (4, 5), (7, 8)) and data.title == "mean ± 2σ (m) against phase"
    np.testing.assert_allclose(data.curves[3].values, 2 * data.x)  # y = 2 phase


def test_plot_data_shows_demos_time_normalised_and_skips_excluded_ones() -> None:
    t = np.linspace(0.0, 4.0, 9)  # twice as long as the skill
    summary = DemonstrationView(1, "slow", "api", 9, 4.0, False, "")
    demo = DemonstrationData(summary, t, (1.0 - t / 4.0)[:, None])  # y = phase
    excluded = DemonstrationData(DemonstrationView(2, "x", "api", 9, 4.0, True, ""), t, t[:, None])
    data = plot_data(trajectory_of("position"), [demo, excluded], "mean", "time", 2.0)
    assert [c.label for c in data.curves] == ["y0", "y0 +2σ", "y0 -2σ", "demo 1 y0"]
    np.testing.assert_allclose(data.curves[-1].values, data.curves[0].values, atol=1e-12)
    velocity = plot_data(trajectory_of("position"), [demo], "velocity", "time", 2.0)
    np.testing.assert_allclose(velocity.curves[-1].values, -0.5)  # d(phase)/dt over the skill's 2 s


def test_orientation_angles_in_degrees() -> None:
    half = np.sqrt(0.5)
    np.testing.assert_allclose(
        angles([[1, 0, 0, 0], [half, half, 0, 0], [half, 0, 0, half]]),
        [
            [0, 0, 0],
            [90, 0, 0],
            [0, 0, 90],
        ],
        atol=1e-9,
    )
    with pytest.raises(ValueError, match="only a taskspace skill has an orientation to plot"):
        plot_data(trajectory_of("position"), [], "orientation", "time", 2.0)


def test_marker_values_spike_at_the_nearest_phase() -> None:
    assert marker_values(np.array([0.0, 0.25, 0.5, 0.75, 1.0]), 0.7).tolist() == [0, 0, 0, 1, 0]


def test_reset_examples_reseeds_them_and_keeps_user_skills(tmp_path: Path) -> None:
    store = Store(tmp_path / "s.db")
    studio = Studio(store, simulate=False)
    front = FrontEnd(studio, port=0)
    front.train_examples = False
    try:
        mine = studio.skills.create("mine", {"kind": "position", "n_dims": 2})
        front.reset_examples()
        names = [s.name for s in studio.skills.all()]
        assert names[0] == "mine" and sorted(names[1:]) == sorted(EXAMPLE_SKILLS)
        reach = next(s for s in studio.skills.all() if s.name == "reach to the gap")
        studio.skills.add_via_point(reach.id, ViaPointRecord(0.5, (0.5, -0.2, 1.0)))
        front.reset_examples()
        again = next(s for s in studio.skills.all() if s.name == "reach to the gap")
        assert again.id != reach.id and again.n_via_points == 0 and again.fitted
        assert studio.skills.get(mine.id).name == "mine"
        assert [g.name for g in studio.generalizers.all()] == ["hit ball: where the ball stops"]
    finally:
        front.stop()
        studio.close()
        store.close()


def test_export_for_the_robot_sends_the_joint_trajectory_and_tells_its_ik_error(
    studio: Studio, front: FrontEnd, skill: SkillView
) -> None:
    browser = Downloads()
    exported = front.export_for_robot(browser, "joints-csv", 50.0)  # type: ignore[arg-type]
    ((name, content),) = browser.files
    assert name == exported.file.filename and name.endswith(".csv") and content == exported.file.content
    report = exported.report
    assert report is not None and report.within_tolerance and report.worst_position_error < 1e-3
    assert front.notifier.history[-1] == (f"Exported {name}", report.summary(), "success")
    rows = list(csv.reader(line for line in io.StringIO(content.decode()) if not line.startswith("#")))
    joints = studio.simulation().scene.config.arms["right"].joints
    assert [c for c in rows[0] if c in joints] == list(joints)  # one column per joint of the arm
    assert len(rows) - 1 == len(studio.exports.motion(skill.id, 50.0).time)


@pytest.mark.skipif(importlib.util.find_spec("gym_aloha") is None, reason="gym-aloha is not installed")
def test_a_skill_created_on_aloha_remembers_its_robot(
    studio: Studio, front: FrontEnd, skill: SkillView
) -> None:
    studio.load_scene("aloha/reach")
    created = front.create_skill("aloha skill", {"kind": "taskspace"})
    assert (created.scene, created.arm) == ("aloha/reach", "right")
    position = front.create_skill("aloha values", {"kind": "position", "n_dims": 2})
    assert (position.scene, position.arm) == ("aloha/reach", None)
