"""The "View" folder: camera presets that move every browser's camera.

"Front", "Side" and "Top" look at the work space (the table in front of the robot, which stands
at the origin facing +x) from in front, from the robot's right and from above; "Focus
selection" looks at the selected via-point, else the middle of the skill's mean path, else the
hand, from :data:`FOCUS_DISTANCE` along the studio's initial viewing direction.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from app.errors import ConflictError

if TYPE_CHECKING:
    from app.studio.front import FrontEnd

Vector = tuple[float, float, float]


@dataclass(frozen=True)
class CameraPreset:
    """A camera pose: ``position`` and ``look_at`` in [m], world ``up`` direction."""

    position: Vector
    look_at: Vector
    up: Vector = (0.0, 0.0, 1.0)


#: The fixed presets, by button label.
PRESETS: dict[str, CameraPreset] = {
    "Front": CameraPreset((2.4, -0.1, 1.3), (0.55, -0.1, 0.95)),
    "Side": CameraPreset((0.6, -2.2, 1.3), (0.6, -0.1, 0.95)),
    # Nearly straight down (2.7 degrees off, towards the robot), so orbiting about +z still works.
    "Top": CameraPreset((0.45, -0.1, 3.0), (0.55, -0.1, 0.85)),
}
FOCUS = "Focus selection"
#: Distance in [m] of the camera from the point "Focus selection" looks at.
FOCUS_DISTANCE = 0.8


class CameraPanel:
    """The "View" folder; :meth:`apply` and :meth:`focus` are what its buttons call."""

    def __init__(self, front: FrontEnd) -> None:
        self.front, gui = front, front.server.gui
        initial = front.server.initial_camera
        direction = np.asarray(initial.position, dtype=float) - np.asarray(initial.look_at, dtype=float)
        self.focus_direction = direction / np.linalg.norm(direction)  # (3,) unit, towards the camera
        with gui.add_folder("View", order=60):
            self.buttons = {name: gui.add_button(name) for name in (*PRESETS, FOCUS)}
        for name, preset in PRESETS.items():
            self.buttons[name].on_click(front.callback(self.apply, preset))
        self.buttons[FOCUS].on_click(front.callback(self.focus))

    def apply(self, preset: CameraPreset) -> None:
        """Move the camera of every connected browser to ``preset``."""
        for client in self.front.server.get_clients().values():
            with client.atomic():
                client.camera.position = preset.position  # moves look_at along; set it after
                client.camera.look_at = preset.look_at
                client.camera.up_direction = preset.up

    def focus_point(self) -> np.ndarray:
        """(3,) what "Focus selection" looks at: selected via-point, else mean path, else hand.

        Raises:
            ConflictError: Nothing is drawn and there is no simulation.
        """
        front = self.front
        trajectory, selected = front.trajectory, front.via_panel.selected
        drawing = trajectory.drawing
        if drawing is not None and selected is not None:
            handle = next((h for h in drawing.handles if h.phase == selected.phase), None)
            if handle is not None:
                return np.asarray(handle.position, dtype=float)
        if drawing is not None and drawing.mean is not None:
            low, high = drawing.mean.min(axis=0), drawing.mean.max(axis=0)
            return (low + high) / 2.0
        if front.studio.has_simulation:
            return np.asarray(front.studio.simulation().hand_pose()[:3], dtype=float)
        raise ConflictError("nothing to focus on: select a skill or a via-point")

    def focus(self) -> CameraPreset:
        """Look at :meth:`focus_point` from :data:`FOCUS_DISTANCE`; the preset applied."""
        point = self.focus_point()
        position = point + FOCUS_DISTANCE * self.focus_direction
        preset = CameraPreset(_vector(position), _vector(point))
        self.apply(preset)
        return preset


def _vector(values: np.ndarray) -> Vector:
    x, y, z = (float(v) for v in values)
    return (x, y, z)
