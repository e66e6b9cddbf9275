"""GUI panels of the selected skill: the skill picker with its info, downloads and sub-panels, and the via-points.

Panels only build controls and show what the front end hands them; every action goes to a
:class:`~app.studio.front.FrontEnd` method on the front end's worker, errors shown as
notifications (through ``front.callback``; an uploaded file is handed over with its bytes).
Values the server assigns while redrawing are set quietly (:class:`~app.studio.quiet.Quiet`),
so a redraw never acts as a user change.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np
import viser

from app.errors import ConflictError
from app.io.recordings import UPLOAD_FORMATS
from app.io.trajectories import TRAJECTORY_FORMATS
from app.service.exports import MAX_RATE
from app.service.views import DepartureView, SkillView, ViaPointView
from app.skills import ViaPointChange
from app.studio.demo_panel import DemoPanel
from app.studio.drawing import SkillDrawing
from app.studio.manage_panel import ManagePanel
from app.studio.plot_panel import N_PLOT, PlotPanel

if TYPE_CHECKING:
    from app.studio.front import FrontEnd

NONE = "(none)"
MODES = ("auto", "elementary", "conditioning")


#: What "Export for the robot" writes: the joint trajectory files and ROS 2 MCAP.
ROBOT_FORMATS = ("joints-csv", "joints-npz", "joints-json", "mcap")


class SkillPanel:
    """The "Skill" folder (dropdown "Skill", "Show samples", info, "Upload demos", the trajectory
    download) with the folders of the selected skill: "Manage skills" (:class:`ManagePanel`),
    "Demonstrations" (:class:`DemoPanel`) and "Plot" (:class:`PlotPanel`)."""

    def __init__(self, front: FrontEnd) -> None:
        self.front, gui = front, front.server.gui
        self._ids: dict[str, int] = {}
        self._names: dict[int, str] = {}
        with gui.add_folder("Skill", order=0):
            self.dropdown = gui.add_dropdown("Skill", (NONE,), initial_value=NONE)
            self.samples = gui.add_checkbox("Show samples", False, hint="Draw 5 samples of the skill")
            self.info = gui.add_markdown("No skill selected.")
            self.upload = gui.add_upload_button(
                "Upload demos",
                icon=viser.Icon.UPLOAD,
                mime_type=",".join(UPLOAD_FORMATS),  # the file chooser's filter
                hint=f"Add the demonstrations of a {', '.join(UPLOAD_FORMATS)} file to the skill "
                "(.mcap: a ROS 2 recording, .zip: a LeRobot dataset)",
            )
            self.pick = gui.add_text(
                "Recording picks",
                "",
                hint="For an .mcap: the topic (blank: its only pose or joint topic); for a LeRobot "
                ".zip: the columns, comma-separated (blank: observation.state)",
            )
            self.joint_angles = gui.add_checkbox(
                "Joint angles of the arm",
                False,
                hint="The recording holds the skill's arm's joint angles: a taskspace skill gets the hand "
                "poses (forward kinematics), a position skill the angles, checked against the joints' ranges",
            )
            self.export_format = gui.add_dropdown("Export format", TRAJECTORY_FORMATS, initial_value="csv")
            self.download = gui.add_button(
                "Download trajectory",
                icon=viser.Icon.DOWNLOAD,
                disabled=True,
                hint="Phase, time, mean, velocity and std of the generated motion",
            )
            self.robot_format = gui.add_dropdown(
                "Robot export",
                ROBOT_FORMATS,
                initial_value="joints-csv",
                hint="Joint trajectory (IK) or ROS 2 MCAP",
            )
            self.robot_rate = gui.add_number("Export rate (Hz)", 100.0, min=1.0, max=MAX_RATE, step=1.0)
            self.robot_export = gui.add_button(
                "Export for the robot",
                icon=viser.Icon.ROBOT,
                disabled=True,
                hint="The mean at the rate: joints by IK within limits, with the worst tracking error",
            )
        self.manage = ManagePanel(front)
        self.demos = DemoPanel(front)
        self.plots = PlotPanel(front)
        front.on_value(self.dropdown, lambda label: front.select_skill(self._ids.get(label)))
        front.on_value(self.samples, front.set_show_samples)
        self.upload.on_upload(self._on_upload)
        self.download.on_click(self._on_download)
        self.robot_export.on_click(self._on_robot_export)

    async def _on_upload(self, event: viser.GuiEvent[viser.GuiUploadButtonHandle]) -> None:
        """Event loop: hand the uploaded file (name, bytes) to the worker."""
        file = event.target.value
        front = self.front
        front.worker.submit(
            front.notifier.guard,
            front.upload_demos,
            file.name,
            file.content,
            self.pick.value,
            self.joint_angles.value,
        )

    async def _on_download(self, event: viser.GuiEvent[viser.GuiButtonHandle]) -> None:
        """Event loop: have the worker send the trajectory file to the browser that asked."""
        front, client = self.front, event.client
        if client is not None:
            front.worker.submit(
                front.notifier.guard, front.download_trajectory, client, self.export_format.value
            )

    async def _on_robot_export(self, event: viser.GuiEvent[viser.GuiButtonHandle]) -> None:
        """Event loop: have the worker send the robot export to the browser that asked."""
        front, client = self.front, event.client
        if client is not None:
            front.worker.submit(
                front.notifier.guard,
                front.export_for_robot,
                client,
                self.robot_format.value,
                float(self.robot_rate.value),
            )

    def set_skills(self, skills: list[SkillView]) -> None:
        """Offer these skills (the service's list)."""
        self._ids = {s.name: s.id for s in skills}
        self._names = {s.id: s.name for s in skills}
        with self.front.quiet():
            self.dropdown.options = (NONE, *self._ids)

    def set_selected(self, skill_id: int | None) -> None:
        """Show ``skill_id`` as the selected skill (None: no skill, nothing to upload to)."""
        label = NONE if skill_id is None else self._names.get(skill_id, NONE)
        self.front.quiet.assign(self.dropdown, label)
        self.upload.disabled = skill_id is None
        self.manage.set_selected(None if skill_id is None else self._names.get(skill_id))

    def show(self, skill_id: int | None, drawing: SkillDrawing | None, message: str = "") -> None:
        """Info text, demonstrations and plot of ``skill_id`` drawn as ``drawing`` (None: not
        drawn, ``message`` says why)."""
        demos = self.demos.show(skill_id)
        self.download.disabled = drawing is None
        self.robot_export.disabled = drawing is None or drawing.kind != "taskspace"  # joints need hand poses
        if drawing is None:
            self.info.content = message or "No skill selected."
            self.plots.show(None, demos, skill_id, 0.0)
            return
        n_points = sum(1 for r in drawing.via_points if 0.0 < r.phase < 1.0)
        self.info.content = (
            f"**{drawing.name}** · {drawing.kind} · {drawing.duration:.2f} s · {n_points} via-point(s)"
            + ("" if drawing.mean is not None else " · not drawn in 3D")
            + (f"\n\n{message}" if message else "")
        )
        trajectory = self.front.studio.skills.generate(drawing.skill_id, N_PLOT, velocity="time")
        self.plots.show(trajectory, demos, drawing.skill_id, drawing.duration)


def departure_text(departure: DepartureView | None, taskspace: bool, live: bool = False) -> str:
    """The Via-points folder's line on how far the via-points bend the skill from its
    demonstrations (``live``: of a drag's preview, whose positions only are re-planned)."""
    if departure is None:
        return ""
    text = (
        f"Departure from the demonstrations{' (dragging, positions)' if live else ''}: "
        f"**{departure.peak_sigma:.1f} σ** (at phase {departure.phase:.2f}) · "
        f"{departure.outside_share:.0%} of the motion outside the ±2σ band"
    )
    if not departure.ask_for_demonstration:
        return text
    where = (
        "Record a demonstration here: it is taught at this start and goal and the skill is refit."
        if taskspace
        else "Upload a demonstration at this start and goal (the simulation records task-space skills only)."
    )
    return f"{text}\n\n**⚠ Beyond {departure.threshold:g} σ** the demonstrations say little about this motion. {where}"


class ViaPointPanel:
    """The "Via-points" folder: pick one, edit phase / tolerance / insertion, delete, add, undo, redo."""

    def __init__(self, front: FrontEnd) -> None:
        self.front, gui = front, front.server.gui
        self.records: list[ViaPointView] = []
        self.selected: ViaPointView | None = None
        self._want_phase: float | None = None
        self._labels: dict[str, ViaPointView] = {}
        with gui.add_folder("Via-points", order=10):
            self.dropdown = gui.add_dropdown("Via-point", (NONE,), initial_value=NONE)
            self.phase = gui.add_slider("Via-point phase", 0.0, 1.0, 0.01, 0.5, disabled=True)
            self.tolerance = gui.add_number(
                "Tolerance (m)", 0.0, min=0.0, max=1.0, step=0.001, disabled=True, hint="position_sigma"
            )
            self.mode = gui.add_dropdown("Insertion", MODES, initial_value="auto", disabled=True)
            self.delete = gui.add_button("Delete via-point", disabled=True, color="red")
            self.new_phase = gui.add_slider("New via-point phase", 0.0, 1.0, 0.01, 0.5)
            self.add = gui.add_button("Add via-point", hint="At the new phase, on the mean")
            self.avoid = gui.add_button(
                "Avoid obstacles",
                hint="Place via-points that keep the motion clear of the scene's obstacles (one Undo removes them)",
            )
            self.undo = gui.add_button("Undo", disabled=True)
            self.redo = gui.add_button("Redo", disabled=True)
            self.departure = gui.add_markdown("")
            self.record_here = gui.add_button(
                "Record a demonstration here",
                icon=viser.Icon.PLAYER_RECORD,
                color="orange",
                visible=False,
                hint="Teach the motion at this start and goal by dragging the hand; the skill is refit when you stop",
            )
        self.dropdown.on_update(front.quiet.wrap(lambda _: self._pick(self._labels.get(self.dropdown.value))))
        front.on_value(self.phase, lambda phase: self._change(phase=phase), coalesce="vp-phase")
        front.on_value(self.tolerance, lambda sigma: self._change(position_sigma=sigma), coalesce="vp-sigma")
        front.on_value(self.mode, lambda mode: self._change(mode=mode))
        self.delete.on_click(front.callback(lambda: front.delete_via_point(self._selected_id())))
        self.add.on_click(front.callback(lambda: front.add_via_point(self.new_phase.value)))
        self.avoid.on_click(front.callback(front.avoid_obstacles))
        self.undo.on_click(front.callback(front.undo))
        self.redo.on_click(front.callback(front.redo))
        self.record_here.on_click(front.callback(front.record_demonstration_here))

    def show_departure(self, departure: DepartureView | None, taskspace: bool, live: bool = False) -> None:
        """Say how far the via-points bend the skill from its demonstrations (``live``: a drag's
        preview, positions only); past the threshold offer "Record a demonstration here" (the
        simulation records task-space skills only)."""
        self.departure.content = departure_text(departure, taskspace, live)
        asked = departure is not None and departure.ask_for_demonstration
        self.record_here.visible = asked
        self.record_here.disabled = not taskspace

    def show(self, records: list[ViaPointView], can_undo: bool = False, can_redo: bool = False) -> None:
        """List ``records`` (stored via-points, phase 1 -> 0), keeping the selection by phase;
        Undo and Redo are enabled when the skill's history has a step back or forward."""
        self.records = list(records)
        self.undo.disabled, self.redo.disabled = not can_undo, not can_redo
        self._labels = {f"{i + 1}: phase {r.phase:.3f} · {r.source}": r for i, r in enumerate(self.records)}
        pick = None
        if self.records:
            want = self._want_phase if self._want_phase is not None else self.records[0].phase
            pick = min(self.records, key=lambda r: abs(r.phase - want))
        with self.front.quiet():
            self.dropdown.options = (NONE, *self._labels) if not self._labels else tuple(self._labels)
        self._pick(pick)

    def _pick(self, record: ViaPointView | None) -> None:
        self.selected = record
        self.front.trajectory.highlight(None if record is None else record.phase)
        disabled = record is None
        with self.front.quiet():
            if record is not None:
                self._want_phase = float(record.phase)
                quiet = self.front.quiet
                quiet.assign(self.dropdown, next(k for k, r in self._labels.items() if r is record))
                quiet.assign(self.phase, float(record.phase))
                quiet.assign(self.tolerance, float(record.position_sigma))
                quiet.assign(self.mode, record.mode)
            for control in (self.phase, self.tolerance, self.mode, self.delete):
                control.disabled = disabled

    def _selected_id(self) -> int:
        if self.selected is None:
            raise ConflictError("select a via-point first")
        return int(self.selected.id)

    def _change(self, **changes: ViaPointChange) -> None:
        via_point_id = self._selected_id()
        if "phase" in changes:
            self._want_phase = float(changes["phase"])  # type: ignore[arg-type]
        self.front.update_via_point(via_point_id, **changes)

    def phases(self) -> np.ndarray:
        """Phases of the listed via-points."""
        return np.array([r.phase for r in self.records], dtype=float)
