"""GUI of the live simulation: playback, stop-and-correct, teach by dragging, and the hand gizmo.

The "Playback" folder sends the runner's commands (play, pause, stop, reset, speed, seek) and
shows its state a few times per second. The "Correct and teach" folder stops the robot and
shows a gizmo on the hand (node ``/hand/gizmo``, at the measured hand pose, drawn
:data:`~app.studio.gizmo_style.HAND_OFFSET` above it); dragging it sends
"correct" commands, "Accept" stores the held pose as a via-point, "Record demo" records the hand
while it is dragged. Every action is a :class:`~app.studio.front.FrontEnd` method.
"""

from __future__ import annotations

import time
from typing import TYPE_CHECKING

import numpy as np
import viser

from app.sim.loop import Snapshot
from app.studio.gizmo_style import HAND_OFFSET, StyledGizmo

if TYPE_CHECKING:
    from app.studio.front import FrontEnd

#: Seconds between two state readouts (the snapshots come at 30 Hz).
READOUT_PERIOD = 0.25
HAND_GIZMO = "/hand/gizmo"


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
            self.speed = gui.add_slider("Speed", 0.25, 3.0, 0.05, 1.0)
            self.phase = gui.add_slider("Phase", 0.0, 1.0, 0.01, 1.0, hint="Seek (1 = start, 0 = goal)")
            self.readout = gui.add_markdown("State: –")
        self.buttons = row
        for name, command in (
            ("Play", front.play),
            ("Pause", front.pause),
            ("Stop", front.stop_robot),
            ("Reset", front.reset_robot),
        ):
            row[name].on_click(front.callback(command))
        self.speed.on_update(front.callback(lambda: front.set_speed(self.speed.value), coalesce="speed"))
        self.phase.on_update(front.callback(lambda: front.seek(self.phase.value), coalesce="seek"))
        self._last = 0.0
        self._text = ""

    def show_state(self, snapshot: Snapshot, force: bool = False) -> None:
        """Update the readout from a snapshot, at most every :data:`READOUT_PERIOD` seconds."""
        now = time.perf_counter()
        if not force and now - self._last < READOUT_PERIOD:
            return
        self._last = now
        status = snapshot.status
        text = f"State: **{status.stage}** · phase {status.phase:.3f} · t {snapshot.time:.1f} s"
        if text != self._text:
            self._text = text
            self.readout.content = text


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
                "Stop recording": gui.add_button("Stop recording"),
                "Fit from demos": gui.add_button("Fit from demos"),
            }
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
