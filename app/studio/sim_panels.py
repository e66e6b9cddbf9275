"""GUI of the live simulation: playback, stop-and-correct, teach by dragging, and the hand gizmo.

The "Playback" folder sends the runner's commands (play, pause, stop, reset, speed, seek) and
shows its state a few times per second; its "Phase" slider follows the playback. The "Correct
and teach" folder stops the robot and shows a gizmo on the hand (node ``/hand/gizmo``, at the
measured hand pose, drawn :data:`~app.studio.gizmo_style.HAND_OFFSET` above it); dragging it
sends "correct" commands, "Accept" stores the held pose as a via-point, "Record demo" records
the hand while it is dragged: the "Stop recording" button turns red with the seconds and
millimetres recorded, a line under it says so, and the recorded path is drawn live
(``/record/path``); the stored demonstration is then drawn in its own colour (``/record/demo``)
until it is fitted. Only the controls the state allows are enabled
(:mod:`app.studio.controls_state`, applied at the snapshot rate). Every action is a
:class:`~app.studio.front.FrontEnd` method.
"""

from __future__ import annotations

import threading
import time
from typing import TYPE_CHECKING

import numpy as np
import viser

from app.errors import NotFoundError
from app.service.views import SkillView
from app.sim.live_tasks import LIVE_TASKS
from app.sim.loop import Snapshot
from app.studio.controls_state import CONTROLS, Control, ControlState, enabled_controls
from app.studio.gizmo_style import HAND_OFFSET, StyledGizmo
from app.studio.readouts import playback_text, recording_label, recording_text

if TYPE_CHECKING:
    from app.service.simulation import Simulation
    from app.studio.front import FrontEnd

#: Seconds between two state readouts (the snapshots come at 30 Hz).
READOUT_PERIOD = 0.25
HAND_GIZMO = "/hand/gizmo"
RECORD_PATH, RECORD_DEMO = "/record/path", "/record/demo"
#: Colours of the path being recorded (dark violet, apart from the gizmo arrows) and of the
#: demonstration just recorded (magenta, apart from the orange mean).
RECORD_PATH_COLOUR, RECORD_DEMO_COLOUR = (130, 0, 150), (200, 40, 200)
#: Most points drawn of a recorded path (longer ones are drawn every k-th point).
MAX_PATH_POINTS = 400


class PlaybackPanel:
    """The "Playback" folder: Play, Pause, Stop, Reset, "Speed", "Phase" (seek) and a readout."""

    def __init__(self, front: FrontEnd) -> None:
        self.front, gui = front, front.server.gui
        with gui.add_folder("Playback", order=20):
            row = {
                name: gui.add_button(name, icon=icon)
                for name, icon in (
                    ("Play", viser.Icon.PLAYER_PLAY),
                    ("Pause", viser.Icon.PLAYER_PAUSE),
                    ("Stop", viser.Icon.PLAYER_STOP),
                    ("Reset", viser.Icon.REFRESH),
                )
            }
            self.speed = gui.add_slider("Speed", 0.25, 3.0, 0.05, 1.0, hint="Temporal factor (×)")
            self.phase = gui.add_slider("Phase", 0.0, 1.0, 0.01, 1.0, hint="Seek (1 = start, 0 = goal)")
            self.readout = gui.add_markdown("State: –")
            self.last_run = gui.add_button(
                "Download last run",
                icon=viser.Icon.DOWNLOAD,
                hint="What the simulation did in the last run (joints, hand, plan, wrist force) as ROS 2 MCAP",
            )
        self.buttons = row
        self.controls: dict[str, viser.GuiButtonHandle | viser.GuiSliderHandle[float]] = {
            **row,
            "Speed": self.speed,
            "Phase": self.phase,
        }
        for name, command in (
            ("Play", front.play),
            ("Pause", front.pause),
            ("Stop", front.stop_robot),
            ("Reset", front.reset_robot),
        ):
            row[name].on_click(front.callback(command))
        self.last_run.on_click(self._on_last_run)
        front.on_value(self.speed, front.set_speed, coalesce="speed")
        front.on_value(self.phase, front.seek, coalesce="seek")  # the slider follows the robot between
        self._last = 0.0
        self._text = ""
        self._lock = threading.Lock()
        self._enabled: frozenset[Control] | None = None
        self._skill: SkillView | None = None  # the selected skill's summary, read on changes

    async def _on_last_run(self, event: viser.GuiEvent[viser.GuiButtonHandle]) -> None:
        """Event loop: have the worker send the last run's log to the browser that asked."""
        front, client = self.front, event.client
        if client is not None:
            front.worker.submit(front.notifier.guard, front.download_last_run, client)

    def show_state(self, snapshot: Snapshot, force: bool = False) -> None:
        """Loop thread: enable the controls the snapshot's state allows (at every snapshot);
        update the readout, the "Phase" slider and a running recording's indicator at most every
        :data:`READOUT_PERIOD` seconds (``force``: now)."""
        self.refresh_controls(snapshot)
        now = time.perf_counter()
        if not force and now - self._last < READOUT_PERIOD:
            return
        self._last = now
        front = self.front
        if not front.studio.has_simulation:
            return
        sim, status = front.studio.simulation(), snapshot.status
        task = sim.task_name
        text = playback_text(
            status.stage,
            status.phase,
            snapshot.time,
            status.readout.get("speed") if task is None else None,
            periodic=task is not None and LIVE_TASKS[task].periodic,
        )
        if text != self._text:
            self._text = text
            self.readout.content = text
        if task is None:  # the slider seeks the skill's phase, never a task's
            value = round(float(status.phase), 2)
            if value != self.phase.value:
                front.quiet.assign(self.phase, value)
        correction = front.correction
        correction.show_recording(sim)
        if correction.demo_skill is not None and correction.demo_skill != front.skill_id:
            correction.hide_demonstration()

    def refresh_controls(self, snapshot: Snapshot | None = None, reload: bool = False) -> frozenset[Control]:
        """Enable exactly the controls of both folders that the state allows, disable the rest.

        Args:
            snapshot: The simulation's state (default: its latest snapshot).
            reload: Read the selected skill's summary again (it changed).

        Returns:
            The enabled controls.
        """
        state = self.control_state(snapshot, reload)
        enabled = enabled_controls(state)
        with self._lock:
            if enabled != self._enabled:
                self._enabled = enabled
                handles: dict[str, viser.GuiButtonHandle | viser.GuiSliderHandle[float]] = {
                    **self.controls,
                    **self.front.correction.buttons,
                }
                for control in CONTROLS:
                    handles[control].disabled = control not in enabled
        return enabled

    def control_state(self, snapshot: Snapshot | None = None, reload: bool = False) -> ControlState:
        """What decides the enabled controls now (see :class:`~app.studio.controls_state.ControlState`)."""
        front = self.front
        skill_id = front.skill_id
        skill = self._skill
        if skill_id is not None and (reload or skill is None or skill.id != skill_id):
            try:
                skill = front.studio.skills.get(skill_id)
            except NotFoundError:
                skill = None
            self._skill = skill
        view = skill if skill is not None and skill.id == skill_id else None
        selected = skill_id is not None
        taskspace = view is not None and view.kind == "taskspace"
        n_demonstrations = 0 if view is None else view.n_demonstrations
        if not front.studio.has_simulation:
            return ControlState(selected, taskspace, n_demonstrations)
        sim = front.studio.simulation()
        snapshot = snapshot if snapshot is not None else sim.latest()
        runner = sim.task_name is None
        stage, phase = ("idle", 1.0) if snapshot is None else (snapshot.status.stage, snapshot.status.phase)
        return ControlState(
            selected,
            taskspace,
            n_demonstrations,
            runner=runner,
            playable=runner and sim.playable and sim.skill_id == skill_id,
            stage=stage,
            phase=float(phase),
            recording=sim.recording,
        )


class CorrectionPanel:
    """The "Correct and teach" folder and the hand gizmo."""

    def __init__(self, front: FrontEnd) -> None:
        self.front, gui = front, front.server.gui
        with gui.add_folder("Correct and teach", order=30):
            self.buttons = {
                "Stop and correct": gui.add_button("Stop and correct", color="orange"),
                "Accept": gui.add_button("Accept", color="green"),
                "Resume": gui.add_button("Resume"),
                "Record demo": gui.add_button("Record demo", icon=viser.Icon.PLAYER_RECORD),
                "Stop recording": gui.add_button("Stop recording", icon=viser.Icon.PLAYER_STOP),
                "Fit from demos": gui.add_button("Fit from demos"),
            }
            self.recording = gui.add_markdown("", visible=False)
            self.tolerance = gui.add_number("Accept tolerance (m)", 0.0, min=0.0, max=1.0, step=0.001)
        actions = {
            "Stop and correct": front.stop_and_correct,
            "Accept": lambda: front.accept(self.tolerance.value),
            "Resume": front.resume,
            "Record demo": front.record_demo,
            "Stop recording": front.stop_recording,
            "Fit from demos": front.fit_from_demos,
        }
        for name, action in actions.items():
            self.buttons[name].on_click(front.callback(action))
        self.styled = StyledGizmo(front.server.scene, HAND_GIZMO, "hand", visible=False)
        self.gizmo = self.styled.handle
        self.gizmo.on_update(self._on_update)
        self._lock = threading.RLock()  # the recording's drawings (loop thread and worker)
        self.path: viser.SplineCatmullRomHandle | None = None
        self.demo: viser.SplineCatmullRomHandle | None = None
        self.demo_skill: int | None = None

    @property
    def visible(self) -> bool:
        """Whether the hand gizmo is shown."""
        return bool(self.gizmo.visible)

    def show_hand(self, pose: np.ndarray) -> None:
        """Show the gizmo at the hand pose (7,) [x, y, z, qw, qx, qy, qz], HAND_OFFSET above the hand."""
        self.styled.set_pose(np.asarray(pose[:3], dtype=float) + HAND_OFFSET, pose[3:7])
        self.gizmo.visible = True

    def hide_hand(self) -> None:
        """Hide the gizmo."""
        self.gizmo.visible = False

    def show_recording(self, sim: Simulation) -> None:
        """Show the simulation's running recording, if any: the red "Stop recording" button with
        its seconds and millimetres, the indicator line and the recorded path; else none of them."""
        button = self.buttons["Stop recording"]
        with self._lock:  # read and drawn together: a recording that just ended leaves no path
            status = sim.recording_status()
            if status is None:
                button.label, button.color = "Stop recording", None
                self.recording.visible = False
                self._remove_path()
                return
            button.label, button.color = recording_label(status), "red"
            self.recording.content = recording_text(status)
            self.recording.visible = True
            path = sim.recorded_path()
            if len(path) >= 2:
                points = _thin(path, MAX_PATH_POINTS).astype(np.float32)
                self.path = self.front.server.scene.add_spline_catmull_rom(
                    RECORD_PATH, points, thickness=0.006, color=RECORD_PATH_COLOUR
                )

    def show_demonstration(self, skill_id: int, positions: np.ndarray) -> None:
        """Draw the demonstration just recorded for ``skill_id``, positions (n, 3) [m], in its own colour."""
        with self._lock:
            self._remove_path()
            self.hide_demonstration()
            self.demo = self.front.server.scene.add_spline_catmull_rom(
                RECORD_DEMO,
                _thin(positions, MAX_PATH_POINTS).astype(np.float32),
                thickness=0.007,
                color=RECORD_DEMO_COLOUR,
            )
            self.demo_skill = skill_id

    def hide_demonstration(self) -> None:
        """Remove the drawing of the demonstration just recorded."""
        with self._lock:
            demo, self.demo, self.demo_skill = self.demo, None, None
            if demo is not None:
                demo.remove()

    def _remove_path(self) -> None:
        path, self.path = self.path, None
        if path is not None:
            path.remove()

    async def _on_update(self, event: viser.TransformControlsEvent) -> None:
        if event.phase == "start" or not self.gizmo.visible:
            return
        position, wxyz = np.array(event.target.position) - HAND_OFFSET, np.array(event.target.wxyz)
        self.front.worker.submit(
            self.front.notifier.guard,
            self.front.correct,
            position,
            wxyz,
            coalesce="hand" if event.phase == "update" else None,
        )


def _thin(points: np.ndarray, most: int) -> np.ndarray:
    """(m, 3) every k-th of ``points`` (n, 3), the last one included, with m <= ``most`` + 1."""
    step = max(1, -(-len(points) // most))
    return points[::step] if (len(points) - 1) % step == 0 else np.vstack([points[::step], points[-1:]])
