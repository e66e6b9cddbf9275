"""What the front end does with the selected skill: select, redraw, drag, edit via-points, manage
skills and demonstrations, upload demos, download the trajectory.

A mixin of :class:`~app.studio.front.FrontEnd` (which owns the attributes declared here). A drag
"update" previews the re-planned mean through the service without storing anything and moves
only the mean path; "end" stores the via-point, and the service's "skill" event redraws
everything. An uploaded file is decoded by :mod:`app.io.demos`, as REST uploads and the CLI
decode it; a downloaded trajectory is encoded by :mod:`app.io.trajectories`, as the REST route
encodes it. Every change goes through :class:`~app.service.Studio`.
"""

from __future__ import annotations

import threading
import time
from pathlib import PurePath

import numpy as np
import numpy.typing as npt
import viser
from pydantic import ValidationError

from app.errors import ConflictError, NotFoundError
from app.io.demos import DemoFileError
from app.io.recordings import RECORDING_FORMATS, RecordingOptions, decode_upload
from app.io.trajectories import TrajectoryFile, TrajectoryFormat, encode_trajectory
from app.seed import reset_examples
from app.service import Studio
from app.service.avoidance import Avoidance
from app.service.exports import Exported, ExportFormat
from app.service.views import DemonstrationView, SkillView, ViaPointView
from app.sim.scene import SCENE_NAME
from app.skills import SkillConfigDict, ViaPointChange, ViaPointRecord
from app.studio.drawing import N_SAMPLES, N_STEPS, SkillDrawing, drag_value, skill_drawing, to_points
from app.studio.generalize_view import GeneralizeView
from app.studio.notify import Notifier
from app.studio.panels import SkillPanel, ViaPointPanel
from app.studio.trajectory_view import TrajectoryView
from app.studio.worker import Worker
from vmp.exceptions import ShapeError

#: Latencies kept in ``drag_latencies``.
MAX_LATENCIES = 10_000


class SkillActions:
    """Skill selection, drawing, drags and via-point edits of the front end."""

    studio: Studio
    skill_id: int | None
    max_upload_bytes: int
    show_samples: bool
    drag_latencies: list[float]
    notifier: Notifier
    worker: Worker
    trajectory: TrajectoryView
    skill_panel: SkillPanel
    via_panel: ViaPointPanel
    generalize: GeneralizeView
    _lock: threading.RLock
    #: Whether "Reset examples" trains the hit-ball generalizer (a background job; tests skip it).
    train_examples: bool = True
    #: A skill selected before it was fitted: the simulation takes it once it is.
    _select_when_fitted: int | None = None
    #: The skill whose last drawing was past the departure threshold (its warning was shown).
    _departure_asked: int | None = None

    def select_skill(self, skill_id: int | None) -> None:
        """Draw ``skill_id`` and make it the simulation's skill (None: draw nothing); an unfitted
        skill is only drawn, and goes to the simulation once it is fitted."""
        self.show_skill(skill_id)
        self._select_when_fitted = None
        if skill_id is None:
            return
        if not self.studio.has_simulation:
            return
        if self.studio.skills.get(skill_id).fitted:
            self.studio.select(skill_id)
        else:
            self._select_when_fitted = skill_id

    def show_skill(self, skill_id: int | None) -> None:
        """Draw ``skill_id`` without selecting it in the simulation."""
        with self._lock:
            self.skill_id = skill_id
            self.skill_panel.set_selected(skill_id)
            self.redraw()
            self.generalize.refresh(skill_id)

    def set_show_samples(self, show: bool) -> None:
        """Draw samples of the skill or not."""
        self.show_samples = bool(show)
        self.redraw()

    def redraw(self) -> None:
        """Draw the current skill from the service."""
        with self._lock:
            if self.skill_id is None:
                self.trajectory.clear()
                self.via_panel.show([])
                self.skill_panel.show(None, None)
                return
            try:
                drawing = skill_drawing(
                    self.studio.skills, self.skill_id, N_STEPS, N_SAMPLES if self.show_samples else 0
                )
            except (ConflictError, NotFoundError) as error:
                self.trajectory.clear()
                self.via_panel.show([])
                self.skill_panel.show(self.skill_id, None, str(error))
                return
            self.trajectory.show(drawing, self.show_samples)
            self.via_panel.show(drawing.via_points, can_undo=drawing.can_undo, can_redo=drawing.can_redo)
            self.via_panel.show_departure(drawing.departure, drawing.kind == "taskspace")
            self._warn_departure(drawing)
            self.skill_panel.show(self.skill_id, drawing)
            if self._select_when_fitted == self.skill_id:  # fitted now: into the simulation
                self.worker.submit(self.notifier.guard, self.select_skill, self.skill_id)

    def _warn_departure(self, drawing: SkillDrawing) -> None:
        """A warning when a change takes the skill past the departure threshold (once per crossing)."""
        departure = drawing.departure
        if departure is None or not departure.ask_for_demonstration:
            self._departure_asked = None
            return
        if self._departure_asked != drawing.skill_id:
            self.notifier.notify(
                "Beyond the demonstrations",
                f"The via-points bend {drawing.name!r} {departure.peak_sigma:.1f} σ from its demonstrations: "
                "record a demonstration here (Via-points folder)",
                "warning",
            )
        self._departure_asked = drawing.skill_id

    # ------------------------------------------------------------------ dragging
    def gizmo_event(self, key: str, drag_phase: str, position: np.ndarray, wxyz: np.ndarray) -> None:
        """Event loop: hand a gizmo event to the worker (updates of one gizmo coalesce)."""
        received = time.perf_counter()
        drawing = self.trajectory.drawing
        handle = None if drawing is None else next((h for h in drawing.handles if h.key == key), None)
        if drawing is None or handle is None or drag_phase == "start":
            return
        self.worker.submit(
            self.notifier.guard,
            self.on_drag,
            drawing.skill_id,
            handle.phase,
            position,
            wxyz,
            drag_phase,
            received,
            coalesce=("drag", key) if drag_phase == "update" else None,
        )

    def on_drag(
        self,
        skill_id: int,
        phase: float,
        position: npt.ArrayLike,
        wxyz: npt.ArrayLike,
        phase_name: str,
        received: float | None = None,
    ) -> ViaPointView | None:
        """A gizmo drag event: "update" re-plans the drawn mean live, "end" stores a via-point.

        "update" previews a position-only via-point (only positions are drawn) and moves the
        mean; nothing is stored. "end" stores ``ViaPointRecord(phase, position, orientation,
        ..., source="drag")`` (replacing the via-point at that phase; phase 1 is the start and
        0 the goal), keeping the tolerances and mode of a via-point stored there; for a
        task-space skill the orientation is stored if the gizmo was turned or it was
        constrained already, else it stays free.

        Args:
            phase: The dragged point's phase (1 = start, 0 = goal).
            position: (3,) world position of the gizmo. wxyz: (4,) its orientation.
            phase_name: "start" (nothing), "update" or "end".
            received: perf_counter() when the event arrived (default: now).

        Returns:
            The stored via-point after "end", else None.
        """
        start = time.perf_counter() if received is None else received
        if phase_name not in ("update", "end"):
            return None
        drawing = self.trajectory.drawing
        handle = None
        if drawing is not None and drawing.skill_id == skill_id:
            kind, n_dims = drawing.kind, drawing.n_dims
            handle = next((h for h in drawing.handles if h.phase == phase), None)
        else:
            info = self.studio.skills.get(skill_id)
            kind, n_dims = info.kind, info.config.n_dims
        base = None if handle is None else handle.record
        value = drag_value(kind, n_dims, position)
        sigma = 0.0 if base is None else base.position_sigma
        mode = "auto" if base is None else base.mode
        if phase_name == "update":  # positions only: the drawn mean does not depend on orientations
            record = ViaPointRecord(phase, value, None, sigma, mode=mode, source="drag")
            mean, departure = self.studio.skills.drag_preview(skill_id, record, N_STEPS)
            points = to_points(mean, kind)
            with self._lock:
                if points is not None and skill_id == self.skill_id:
                    self.trajectory.set_mean(points)
                    if departure is not None:
                        self.via_panel.show_departure(departure, kind == "taskspace", live=True)
            self.drag_latencies.append(time.perf_counter() - start)
            del self.drag_latencies[:-MAX_LATENCIES]
            return None
        orientation = None  # kept free unless it was constrained or the gizmo was turned
        if kind == "taskspace":
            turned = handle is None or abs(float(np.dot(handle.wxyz, np.asarray(wxyz, float)))) < 1 - 1e-6
            if turned or (base is not None and base.orientation is not None):
                orientation = tuple(float(v) for v in wxyz)
        turn = 0.0 if base is None else base.orientation_sigma
        record = ViaPointRecord(phase, value, orientation, sigma, turn, mode, source="drag")
        try:
            return self.studio.skills.add_via_point(skill_id, record)
        except Exception:
            self.redraw()  # back to the stored skill, gizmo included
            raise
        finally:
            self.studio.skills.end_preview(skill_id)

    # ------------------------------------------------------------------ via-points
    def _need_skill(self) -> int:
        if self.skill_id is None:
            raise ConflictError("select a skill first")
        return self.skill_id

    def add_via_point(self, phase: float) -> ViaPointView:
        """A via-point at ``phase`` on the mean's position there."""
        skill_id = self._need_skill()
        taskspace = self.studio.skills.get(skill_id).kind == "taskspace"
        value = self.studio.skills.mean(skill_id, [float(phase)])[0]
        position = tuple(float(v) for v in (value[:3] if taskspace else value))
        return self.studio.skills.add_via_point(
            skill_id, ViaPointRecord(float(phase), position, source="button")
        )

    def update_via_point(self, via_point_id: int, **changes: ViaPointChange) -> ViaPointView:
        """Change a stored via-point (phase, position_sigma, mode, ...)."""
        return self.studio.skills.update_via_point(self._need_skill(), via_point_id, **changes)

    def delete_via_point(self, via_point_id: int) -> None:
        """Delete a stored via-point."""
        self.studio.skills.delete_via_point(self._need_skill(), via_point_id)

    def avoid_obstacles(self) -> Avoidance:
        """Place via-points that keep the skill clear of its scene's obstacles (one undo removes
        them) and say what they did."""
        result = self.studio.avoidance.avoid(self._need_skill())
        if not result.via_points:
            self.notifier.notify(
                "Already clear",
                f"the motion keeps {result.gap_before:.3f} m from every obstacle (margin {result.margin:g} m)",
                "info",
            )
        else:
            phases = ", ".join(f"{view.phase:.2f}" for view in result.via_points)
            count = len(result.via_points)
            body = (
                f"{count} via-point{'s' if count > 1 else ''} at phase{'s' if count > 1 else ''} {phases}: the closest approach went "
                f"from {result.gap_before:.3f} m to {result.gap_after:.3f} m. Drag them like any other; Undo removes them."
            )
            reach = result.reach
            if reach is not None:
                body += (
                    (
                        " The arm follows it"
                        if reach.within_tolerance
                        else f" The arm cannot follow it: {reach.summary}"
                    )
                    + f" (lowest manipulability {reach.min_manipulability:.3g} at phase {reach.manipulability_phase:.2f})."
                )
            good = result.clear and (reach is None or reach.within_tolerance)
            title = (
                "Obstacles avoided"
                if good
                else "Obstacles not cleared"
                if not result.clear
                else "Out of reach"
            )
            self.notifier.notify(title, body, "success" if good else "warning")
        return result

    def undo(self) -> list[ViaPointView]:
        """Undo the last via-point change."""
        return self.studio.skills.undo(self._need_skill())

    def redo(self) -> list[ViaPointView]:
        """Redo the last undone via-point change."""
        return self.studio.skills.redo(self._need_skill())

    # ------------------------------------------------------------------ skills
    def create_skill(self, name: str, config: SkillConfigDict) -> SkillView:
        """Create an unfitted skill (``config`` as :class:`~app.skills.SkillConfig` takes it) and
        select it, to upload demonstrations to; it is taught on the loaded scene's robot (and,
        a taskspace skill, on the runner's arm), which it remembers."""
        scene, arm = self._current_place()
        view = self.studio.skills.create(
            name, config, scene, arm if config.get("kind", "taskspace") == "taskspace" else None
        )
        self.select_skill(view.id)
        self.notifier.notify("Skill created", f"{view.name!r}: upload demonstrations, then fit", "success")
        return view

    def _current_place(self) -> tuple[str | None, str | None]:
        """The loaded scene (None: none, or an MJCF path, which a skill does not store) and the
        skill runner's arm."""
        if not self.studio.has_simulation:
            return None, None
        state = self.studio.simulation().state()
        if SCENE_NAME.fullmatch(state.scene) is None:
            return None, None
        return state.scene, state.arm

    def rename_skill(self, name: str) -> SkillView:
        """Rename the selected skill."""
        return self.studio.skills.update(self._need_skill(), name=name)

    def duplicate_skill(self, name: str) -> SkillView:
        """Copy the selected skill as ``name`` and select the copy."""
        view = self.studio.skills.duplicate(self._need_skill(), name)
        self.select_skill(view.id)
        return view

    def delete_skill(self, skill_id: int) -> None:
        """Delete ``skill_id`` with everything attached to it (the GUI asks first)."""
        name = self.studio.skills.get(skill_id).name
        self.studio.skills.delete(skill_id)
        self.notifier.notify("Skill deleted", repr(name))

    def reset_examples(self) -> None:
        """Replace the bundled example skills with fresh ones (other skills stay); the selected
        skill stays unless it was an example, then the new reach example is selected."""
        reset_examples(self.studio, train=self.train_examples)
        skills = self.studio.skills.all()
        if self.skill_id not in {s.id for s in skills}:
            self.select_skill(next((s.id for s in skills if s.kind == "taskspace" and s.fitted), None))
        self.notifier.notify("Examples reset", "The bundled example skills were seeded again", "success")

    def download_trajectory(self, client: viser.ClientHandle, fmt: TrajectoryFormat) -> TrajectoryFile:
        """Send the selected skill's generated motion as a ``fmt`` file to ``client``'s browser."""
        skill_id = self._need_skill()
        trajectory = self.studio.skills.generate(skill_id, N_STEPS, velocity="time")
        file = encode_trajectory(trajectory, self.studio.skills.get(skill_id).name, fmt)
        client.send_file_download(file.filename, file.content, save_immediately=True)
        return file

    def export_for_robot(self, client: viser.ClientHandle, fmt: ExportFormat, rate: float) -> Exported:
        """Send the selected skill's mean at ``rate`` Hz as a joint trajectory or MCAP ``fmt`` file
        to ``client``'s browser; a notification gives the IK's worst tracking error (a warning
        naming the phases out of reach, if any)."""
        skill_id = self._need_skill()
        exported = self.studio.exports.export(skill_id, fmt, rate)
        client.send_file_download(exported.file.filename, exported.file.content, save_immediately=True)
        report = exported.report
        if report is not None:
            level = "success" if report.within_tolerance else "warning"
            self.notifier.notify(f"Exported {exported.file.filename}", report.summary(), level)
        return exported

    # ------------------------------------------------------------------ demonstrations
    def set_demo_excluded(self, demo_id: int, excluded: bool) -> DemonstrationView:
        """Leave a demonstration of the selected skill out of fitting, or take it in again."""
        return self.studio.skills.set_excluded(self._need_skill(), demo_id, excluded)

    def delete_demonstration(self, demo_id: int) -> None:
        """Delete a demonstration of the selected skill."""
        self.studio.skills.delete_demonstration(self._need_skill(), demo_id)

    def _recording_options(
        self, skill_id: int, filename: str, pick: str, joint_angles: bool
    ) -> RecordingOptions:
        """What the "Recording picks" text and "Joint angles of the arm" choose for ``filename``: a
        task-space skill gets the arm's hand poses (forward kinematics), a position skill the
        angles themselves, checked against the joints' ranges."""
        suffix = PurePath(filename).suffix.lower()
        if suffix not in RECORDING_FORMATS:
            return RecordingOptions()
        skill, arm = self.studio.skills.get(skill_id), None
        if joint_angles:
            if skill.scene is None or skill.arm is None:
                raise ConflictError(
                    f"skill {skill.name!r} names no scene and arm whose joint angles the recording holds: "
                    "set them in Manage skills"
                )
            arm = f"{skill.scene}:{skill.arm}"
        chosen = {"forward_kinematics" if skill.kind == "taskspace" else "joint_space": arm}
        pick = pick.strip()
        if suffix == ".mcap":
            return RecordingOptions.parse(topic=pick or None, **chosen)
        return RecordingOptions.parse(columns=[c for c in pick.split(",") if c.strip()], **chosen)

    def upload_demos(
        self, filename: str, data: bytes, pick: str = "", joint_angles: bool = False
    ) -> list[DemonstrationView]:
        """Store the demonstrations of an uploaded file on the selected skill, all or none.

        A success notification says how many demonstrations, samples and seconds were added.

        Args:
            filename: The file's name; its suffix (.json, .csv, .npz, or a recording: .mcap,
                .zip of a LeRobot dataset) says the format.
            data: The file's bytes, at most :attr:`max_upload_bytes`.
            pick: A recording's topic (.mcap) or comma-separated columns (.zip); blank: the default.
            joint_angles: The recording holds the joint angles of the skill's arm (see
                :meth:`_recording_options`).

        Returns:
            The stored demonstrations.

        Raises:
            ConflictError: No skill is selected.
            DemoFileError: The file is too large, cannot be decoded, or its demonstrations do
                not fit the skill; the message names the file and what is wrong. Nothing is stored.
        """
        skill_id = self._need_skill()
        try:
            if len(data) > self.max_upload_bytes:
                raise DemoFileError(
                    f"{len(data)} bytes; a file may have at most {self.max_upload_bytes} bytes"
                )
            options = self._recording_options(skill_id, filename, pick, joint_angles)
            views = self.studio.skills.add_demonstrations(skill_id, decode_upload(filename, data, options))
        except ValidationError as error:
            raise DemoFileError(f"{filename!r}: {_validation_message(error)}") from error
        except ShapeError as error:
            raise DemoFileError(f"{filename!r}: {error}") from error
        samples, seconds = sum(v.n_steps for v in views), sum(v.duration for v in views)
        self.notifier.notify(
            "Demonstrations added",
            f"{len(views)} demonstration(s), {samples} samples, {seconds:.2f} s from {filename!r}",
            "success",
        )
        return views


def _validation_message(error: ValidationError, shown: int = 3) -> str:
    """The first ``shown`` problems of a JSON file, each with where in the file it is."""
    problems = [
        f"{'.'.join(str(part) for part in e['loc']) or 'the file'}: {e['msg']}"
        for e in error.errors(include_url=False)
    ]
    more = len(problems) - shown
    return "; ".join(problems[:shown]) + (f"; and {more} more" if more > 0 else "")
