"""A skill in the 3D view: mean path, uncertainty band, samples and drag gizmos.

Node layout under ``root`` (default ``/skill``)::

    /skill/mean                 spline through the mean positions (N_STEPS points, phase 1 -> 0)
    /skill/band                 translucent tube of radius 2 std about the mean (one mesh)
    /skill/samples/sample_<k>   thin splines of the samples ("Show samples")
    /skill/gizmos/start         transform controls at phase 1 (+ /marker, /label "start")
    /skill/gizmos/via_<k>       one per stored via-point strictly between, from phase 1 to 0,
                                labelled with its number k + 1
    /skill/gizmos/goal          transform controls at phase 0 (+ /marker, /label "goal")

Each kind of gizmo looks as :mod:`app.studio.gizmo_style` says; :meth:`TrajectoryView.highlight`
enlarges the marker of the selected one. Gizmos are kept across redraws (only moved) so a drag
that just ended is not cut off; each calls ``on_gizmo(key, drag_phase, position, wxyz)`` on
viser's event loop, in event order, so the callback must only hand the work on (see
:class:`app.studio.worker.Worker`). A live drag moves only the mean (:meth:`TrajectoryView.set_mean`);
the band follows when the stored skill is redrawn.
"""

from __future__ import annotations

import contextlib
import warnings
from collections.abc import Callable
from typing import Any

import numpy as np
import viser

from app.studio.drawing import SkillDrawing, Tube
from app.studio.gizmo_style import GizmoKind, StyledGizmo

#: ``on_gizmo(key, drag_phase, position (3,), wxyz (4,))``; drag_phase "start" | "update" | "end".
GizmoCallback = Callable[[str, str, np.ndarray, np.ndarray], None]

MEAN_COLOUR = (230, 90, 30)
BAND_COLOUR = (250, 170, 60)
#: Opacity of the band's tube (the mean inside stays visible).
BAND_OPACITY = 0.3
SAMPLE_COLOUR = (120, 120, 140)


class TrajectoryView:
    """Draws one :class:`~app.studio.drawing.SkillDrawing` at a time under ``root``."""

    def __init__(
        self,
        scene_api: viser.SceneApi,
        on_gizmo: GizmoCallback,
        root: str = "/skill",
        atomic: Callable[[], contextlib.AbstractContextManager[Any]] = contextlib.nullcontext,
    ) -> None:
        self.scene, self.root, self._on_gizmo, self._atomic = scene_api, root, on_gizmo, atomic
        self.mean: viser.SplineCatmullRomHandle | None = None
        self.band: viser.MeshHandle | None = None
        self.samples: list[viser.SplineCatmullRomHandle] = []
        self.gizmos: dict[str, viser.TransformControlsHandle] = {}
        self.styled: dict[str, StyledGizmo] = {}
        self.drawing: SkillDrawing | None = None
        self.highlighted: float | None = None
        self._style: tuple[Any, ...] | None = None

    @property
    def phase(self) -> np.ndarray:
        """Phases of the mean's points (empty when nothing is drawn)."""
        return np.zeros(0) if self.drawing is None else self.drawing.phase

    def show(self, drawing: SkillDrawing, show_samples: bool = False) -> None:
        """Draw ``drawing`` (replacing the previous skill; gizmos of the same keys just move)."""
        with self._atomic():
            self.drawing = drawing
            if drawing.mean is None:
                self._clear_paths()
                self._set_gizmos(drawing, [])
                return
            self.set_mean(drawing.mean)
            self._set_band(drawing.band)
            self._set_samples(drawing.samples if show_samples else [])
            self._set_gizmos(drawing, drawing.handles)

    def set_mean(self, points: np.ndarray) -> None:
        """Move the mean path (the fast path of a live drag: one message)."""
        points = np.asarray(points, dtype=np.float32)
        if self.mean is None or len(self.mean.points) != len(points):
            self._remove(self.mean)
            self.mean = self.scene.add_spline_catmull_rom(
                f"{self.root}/mean", points, thickness=0.008, color=MEAN_COLOUR, curve_type="catmullrom"
            )
        else:
            self.mean.points = points

    def highlight(self, phase: float | None) -> None:
        """Highlight the marker of the handle at ``phase`` (the selected via-point; None: none).

        The choice is kept across redraws, so a gizmo created later at that phase is highlighted.
        """
        self.highlighted = None if phase is None else float(phase)
        handles = [] if self.drawing is None else self.drawing.handles
        for handle in handles:
            styled = self.styled.get(handle.key)
            if styled is not None:
                styled.highlight(handle.phase == self.highlighted)

    def clear(self) -> None:
        """Remove every node of the skill."""
        with self._atomic():
            self.drawing = None
            self._clear_paths()
            for key in list(self.gizmos):
                self._remove_gizmo(key)

    # ------------------------------------------------------------------ internals
    def _clear_paths(self) -> None:
        self._remove(self.mean)
        self._remove(self.band)
        self.mean = self.band = None
        self._set_samples([])

    def _set_band(self, band: Tube | None) -> None:
        if band is None:
            self._remove(self.band)
            self.band = None
            return
        vertices = band.vertices.astype(np.float32)
        if self.band is not None and self.band.vertices.shape == vertices.shape:
            self.band.vertices = vertices  # same rings and sides: the faces stay
            return
        self._remove(self.band)
        self.band = self.scene.add_mesh_simple(
            f"{self.root}/band",
            vertices,
            band.faces,
            color=BAND_COLOUR,
            opacity=BAND_OPACITY,
            side="double",
            cast_shadow=False,
            receive_shadow=False,
        )

    def _set_samples(self, samples: list[np.ndarray]) -> None:
        while len(self.samples) > len(samples):
            self._remove(self.samples.pop())
        for k, points in enumerate(samples):
            if k < len(self.samples) and len(self.samples[k].points) == len(points):
                self.samples[k].points = points
                continue
            if k < len(self.samples):
                self._remove(self.samples[k])
            handle = self.scene.add_spline_catmull_rom(
                f"{self.root}/samples/sample_{k}", points, thickness=0.003, color=SAMPLE_COLOUR
            )
            if k < len(self.samples):
                self.samples[k] = handle
            else:
                self.samples.append(handle)

    def _set_gizmos(self, drawing: SkillDrawing, handles: list[Any]) -> None:
        style = (drawing.kind, drawing.n_dims)
        if style != self._style:
            for key in list(self.gizmos):
                self._remove_gizmo(key)
            self._style = style
        wanted = {h.key: h for h in handles}
        for key in [k for k in self.gizmos if k not in wanted]:
            self._remove_gizmo(key)
        for key, handle in wanted.items():
            gizmo = self.gizmos.get(key)
            if gizmo is None:
                styled = self._add_gizmo(key, drawing, handle.position, handle.wxyz)
                self.styled[key], self.gizmos[key] = styled, styled.handle
            else:
                self.styled[key].set_pose(handle.position, handle.wxyz)
            self.styled[key].highlight(handle.phase == self.highlighted)

    def _remove_gizmo(self, key: str) -> None:
        self.gizmos.pop(key)
        self.styled.pop(key).remove()

    def _add_gizmo(
        self, key: str, drawing: SkillDrawing, position: np.ndarray, wxyz: np.ndarray
    ) -> StyledGizmo:
        planar = drawing.kind != "taskspace" and drawing.n_dims == 2
        kind: GizmoKind = "via" if key.startswith("via_") else "start" if key == "start" else "goal"
        styled = StyledGizmo(
            self.scene,
            f"{self.root}/gizmos/{key}",
            kind,
            label=str(int(key.removeprefix("via_")) + 1) if kind == "via" else None,
            position=position,
            wxyz=wxyz,
            disable_rotations=drawing.kind != "taskspace",
            active_axes=(True, True, not planar),
        )
        gizmo, callback = styled.handle, self._on_gizmo

        async def on_update(event: viser.TransformControlsEvent) -> None:
            callback(key, event.phase, np.array(event.target.position), np.array(event.target.wxyz))

        gizmo.on_update(on_update)
        return styled

    @staticmethod
    def _remove(handle: Any) -> None:
        if handle is not None:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                handle.remove()
