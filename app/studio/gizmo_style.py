"""How each kind of gizmo looks, so start, goal, via-points, the hand and task markers differ.

viser draws every transform control with the same red, green and blue arrows; what tells the
kinds apart is a small marker of the kind's colour and shape at the gizmo's origin and a label
(both child nodes of the gizmo, so they move with it, also while the browser drags it), and the
gizmo's own size. The label hangs below the marker (world -z, re-aimed by
:meth:`StyledGizmo.set_pose` when the gizmo turns), so it covers neither the marker nor the arrows
of an upright gizmo. A highlighted marker (the selected via-point) is larger and lighter.

Node layout under a gizmo ``name``::

    name            the transform controls
    name/marker     icosphere, box or flat disc of the kind's colour
    name/label      the kind's text ("start", "goal", "1", "2", ..., "hand", ...)
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass
from typing import Literal

import numpy as np
import numpy.typing as npt
import viser

GizmoKind = Literal["start", "goal", "via", "hand", "leader", "push", "target"]
MarkerShape = Literal["icosphere", "box", "disc"]
Rgb = tuple[int, int, int]

#: Where the hand gizmo is drawn relative to the hand site, in world axes [m]: above the hand, so
#: it neither hides the hand nor lands on a via-point or the goal drawn on the hand's path.
HAND_OFFSET = (0.0, 0.0, 0.15)
#: A highlighted marker is this many times larger and mixed this far towards white.
HIGHLIGHT_SIZE, HIGHLIGHT_LIGHTEN = 1.8, 0.45


@dataclass(frozen=True)
class GizmoStyle:
    """The look of one kind of gizmo.

    Attributes:
        colour: RGB of the marker (0-255).
        shape: The marker's shape ("disc": a flat cylinder lying in the gizmo's x-y plane).
        size: The marker's radius (icosphere, disc) or half edge (box) in [m].
        scale: Length of the gizmo's arrows in [m].
        line_width: Width of the gizmo's lines in [px].
        label: The label's text (a via-point's is its number instead).
    """

    colour: Rgb
    shape: MarkerShape
    size: float
    scale: float
    line_width: float
    label: str

    @property
    def label_drop(self) -> float:
        """How far below the gizmo's origin the label hangs, in [m]: clear of the highlighted marker."""
        return HIGHLIGHT_SIZE * self.size + 0.01

    def highlighted(self) -> tuple[Rgb, float]:
        """The (colour, size) of the marker when it is highlighted."""
        colour = np.asarray(self.colour, dtype=float)
        light = colour + HIGHLIGHT_LIGHTEN * (255.0 - colour)
        r, g, b = (int(v) for v in np.rint(light))
        return (r, g, b), HIGHLIGHT_SIZE * self.size


STYLES: dict[GizmoKind, GizmoStyle] = {
    "start": GizmoStyle((0, 160, 180), "icosphere", 0.022, 0.12, 2.5, "start"),
    "goal": GizmoStyle((40, 40, 48), "box", 0.02, 0.12, 2.5, "goal"),
    "via": GizmoStyle((130, 60, 220), "icosphere", 0.016, 0.12, 2.5, "via"),
    "hand": GizmoStyle((255, 160, 0), "box", 0.022, 0.15, 3.0, "hand"),
    "leader": GizmoStyle((150, 90, 40), "box", 0.024, 0.15, 2.5, "leader"),
    "push": GizmoStyle((200, 0, 70), "icosphere", 0.024, 0.10, 2.5, "push"),
    "target": GizmoStyle((255, 0, 200), "disc", 0.045, 0.25, 4.0, "target"),
}

Marker = viser.IcosphereHandle | viser.BoxHandle | viser.CylinderHandle


class StyledGizmo:
    """A transform-controls node with its marker and label (see the module docstring).

    Args:
        scene: Where to draw.
        name: The gizmo's node name.
        kind: Which :data:`STYLES` entry it uses.
        label: The label's text (default: the style's).
        position: (3,) initial position in [m]. wxyz: (4,) initial orientation.
        visible: Whether it is shown at first.
        disable_rotations: Translation only.
        active_axes: Which of the x, y, z arrows are drawn.

    Attributes:
        handle: The transform controls (its ``position``/``wxyz`` are the gizmo's pose).
        marker: The marker node. label: The label node. style: The kind's style.
    """

    def __init__(
        self,
        scene: viser.SceneApi,
        name: str,
        kind: GizmoKind,
        label: str | None = None,
        *,
        position: npt.ArrayLike = (0.0, 0.0, 0.0),
        wxyz: npt.ArrayLike = (1.0, 0.0, 0.0, 0.0),
        visible: bool = True,
        disable_rotations: bool = False,
        active_axes: tuple[bool, bool, bool] = (True, True, True),
    ) -> None:
        self.style = style = STYLES[kind]
        self.highlighted = False
        self.handle = scene.add_transform_controls(
            name,
            scale=style.scale,
            line_width=style.line_width,
            disable_rotations=disable_rotations,
            active_axes=active_axes,
            depth_test=False,
            position=np.asarray(position, dtype=float),
            wxyz=np.asarray(wxyz, dtype=float),
            visible=visible,
        )
        self.marker: Marker = _add_marker(scene, f"{name}/marker", style)
        self.label = scene.add_label(
            f"{name}/label", style.label if label is None else label, anchor="top-center"
        )
        self._aim_label()

    def set_pose(self, position: npt.ArrayLike, wxyz: npt.ArrayLike) -> None:
        """Move the gizmo to ``position`` (3,) [m] and ``wxyz`` (4,), its label still below it."""
        self.handle.position = np.asarray(position, dtype=float)
        self.handle.wxyz = np.asarray(wxyz, dtype=float)
        self._aim_label()

    def _aim_label(self) -> None:
        wxyz = np.asarray(self.handle.wxyz, dtype=float)
        w, x, y, z = wxyz / np.linalg.norm(wxyz)
        down_in_gizmo = -2.0 * np.array([x * z - w * y, y * z + w * x, 0.5 - x * x - y * y])  # R^T (0, 0, -1)
        self.label.position = self.style.label_drop * down_in_gizmo

    def highlight(self, on: bool) -> None:
        """Draw the marker larger and lighter (True) or as its kind's style (False)."""
        if on == self.highlighted:
            return
        self.highlighted = on
        colour, size = self.style.highlighted() if on else (self.style.colour, self.style.size)
        self.marker.color = colour
        self.marker.scale = size / self.style.size

    def remove(self) -> None:
        """Remove the gizmo with its marker and label (viser removes a node's children with it)."""
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")  # already removed: nothing to do
            self.handle.remove()


def _add_marker(scene: viser.SceneApi, name: str, style: GizmoStyle) -> Marker:
    if style.shape == "icosphere":
        return scene.add_icosphere(name, style.size, style.colour, subdivisions=2, cast_shadow=False)
    if style.shape == "box":
        edge = 2.0 * style.size
        return scene.add_box(name, style.colour, (edge, edge, edge), cast_shadow=False)
    thickness = 0.006  # a disc just above the surface the gizmo's x-y plane lies on
    return scene.add_cylinder(
        name, style.size, thickness, style.colour, position=(0.0, 0.0, thickness), cast_shadow=False
    )
