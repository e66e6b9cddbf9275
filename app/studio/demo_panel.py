"""The "Demonstrations" folder: a skill's demonstrations listed, drawn in 3D, excluded or deleted.

Each demonstration is listed as ``<k>: <name> · <samples> samples · <seconds> s · <source>``
(``· excluded`` when it is left out of fitting). "Draw" shows none, the selected one or all of
them as thin lines under :data:`ROOT` (``/demos/demo_<id>``; excluded ones grey); "Use for
fitting" stores the selected one's ``excluded`` flag; "Delete demonstration" deletes it. The
panel redraws from the service (:meth:`DemoPanel.show`); stored arrays never change, so they
are read once per demonstration.
"""

from __future__ import annotations

import threading
from collections.abc import Sequence
from typing import TYPE_CHECKING, Literal, get_args

import numpy as np
import viser

from app.errors import ConflictError, NotFoundError
from app.service.views import DemonstrationData, DemonstrationView
from app.studio.drawing import drawable, to_points

if TYPE_CHECKING:
    from app.studio.front import FrontEnd

ROOT = "/demos"
DrawMode = Literal["none", "selected", "all"]
DRAW_MODES: tuple[DrawMode, ...] = get_args(DrawMode)
#: Colours of drawn demonstrations: used for fitting (purple, unlike the gizmos' axes, the
#: orange mean and the grey samples), and excluded.
DEMO_COLOUR = (150, 40, 210)
EXCLUDED_COLOUR = (150, 150, 150)
#: Width of a drawn demonstration in screen pixels (thin at every zoom).
DEMO_THICKNESS = 2.0
NONE = "(none)"


def label(index: int, view: DemonstrationView) -> str:
    """The list entry of the ``index``-th (from 1) demonstration."""
    text = f"{index}: {view.name} · {view.n_steps} samples · {view.duration:.2f} s · {view.source}"
    return text + (" · excluded" if view.excluded else "")


def segments(points: np.ndarray) -> np.ndarray:
    """(n - 1, 2, 3) line segments joining consecutive (n, 3) points."""
    return np.stack([points[:-1], points[1:]], axis=1).astype(np.float32)


class DemoPanel:
    """Lists, draws, excludes and deletes the demonstrations of the front end's skill."""

    def __init__(self, front: FrontEnd) -> None:
        self.front, gui = front, front.server.gui
        self.demos: list[DemonstrationData] = []
        self.lines: dict[int, tuple[viser.LineSegmentsHandle, tuple[int, int, int]]] = {}
        self._arrays: dict[int, tuple[np.ndarray, np.ndarray]] = {}  # by id: stored arrays never change
        self._labels: dict[str, DemonstrationData] = {}
        self._kind: tuple[str, int] | None = None
        self._lock = threading.Lock()
        with gui.add_folder("Demonstrations", order=12):
            self.dropdown = gui.add_dropdown("Demonstration", (NONE,), initial_value=NONE)
            self.draw = gui.add_dropdown(
                "Draw", DRAW_MODES, initial_value="none", hint="Draw demonstrations in 3D"
            )
            self.use = gui.add_checkbox(
                "Use for fitting", True, disabled=True, hint="Unticked: excluded from fits"
            )
            self.delete = gui.add_button("Delete demonstration", color="red", disabled=True)
        self.dropdown.on_update(front.callback(self._redraw_lines))
        self.draw.on_update(front.callback(self._redraw_lines))
        front.on_value(self.use, lambda use: front.set_demo_excluded(self._selected_id(), not use))
        self.delete.on_click(front.callback(lambda: front.delete_demonstration(self._selected_id())))

    @property
    def selected(self) -> DemonstrationData | None:
        """The demonstration picked in the list."""
        return self._labels.get(self.dropdown.value)

    def show(self, skill_id: int | None) -> list[DemonstrationData]:
        """List and draw the demonstrations of ``skill_id`` (None: none); returns them."""
        skills = self.front.studio.skills
        demos: list[DemonstrationData] = []
        kind = None
        if skill_id is not None:
            try:
                info = skills.get(skill_id)
                demos = [
                    DemonstrationData(view, *self._read(skill_id, view.id))
                    for view in skills.demonstrations(skill_id)
                ]
                kind = (info.kind, info.config.n_dims)
            except NotFoundError:  # deleted meanwhile
                demos = []
        with self._lock:
            self.demos, self._kind = demos, kind
            previous = self.selected
            self._labels = {label(i + 1, d.summary): d for i, d in enumerate(self.demos)}
            keep = next(
                (k for k, d in self._labels.items() if previous and d.summary.id == previous.summary.id), None
            )
            quiet = self.front.quiet
            with quiet():
                self.dropdown.options = tuple(self._labels) or (NONE,)
            quiet.assign(self.dropdown, keep or next(iter(self._labels), NONE))
            self._sync_controls()
        self._redraw_lines()
        return list(self.demos)

    def _read(self, skill_id: int, demo_id: int) -> tuple[np.ndarray, np.ndarray]:
        arrays = self._arrays.get(demo_id)
        if arrays is None:
            data = self.front.studio.skills.demonstration(skill_id, demo_id)
            arrays = self._arrays[demo_id] = (data.times, data.values)
        return arrays

    def _sync_controls(self) -> None:
        demo = self.selected
        self.use.disabled = self.delete.disabled = demo is None
        if demo is not None:
            self.front.quiet.assign(self.use, not demo.summary.excluded)

    def _selected_id(self) -> int:
        demo = self.selected
        if demo is None:
            raise ConflictError("select a demonstration first")
        return demo.summary.id

    def _redraw_lines(self) -> None:
        """Draw what "Draw" asks for (and follow the selection's controls)."""
        with self._lock:
            self._sync_controls()
            mode, selected = self.draw.value, self.selected
            shown: Sequence[DemonstrationData] = (
                self.demos if mode == "all" else [selected] if mode == "selected" and selected else []
            )
            kind = self._kind
            if kind is None or not drawable(*kind):
                shown = []
            wanted = {d.summary.id: d for d in shown}
            scene = self.front.server.scene
            with self.front.server.atomic():
                for demo_id in [i for i in self.lines if i not in wanted]:
                    self.lines.pop(demo_id)[0].remove()
                for demo_id, demo in wanted.items():
                    colour = EXCLUDED_COLOUR if demo.summary.excluded else DEMO_COLOUR
                    points = None if kind is None else to_points(demo.values, kind[0])
                    drawn = self.lines.get(demo_id)
                    if points is None or (drawn is not None and drawn[1] == colour):
                        continue
                    handle = scene.add_line_segments(
                        f"{ROOT}/demo_{demo_id}",
                        segments(points),
                        colour,
                        thickness=DEMO_THICKNESS,
                        thickness_units="screen",
                    )
                    self.lines[demo_id] = (handle, colour)
