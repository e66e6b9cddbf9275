"""A skill in the 3D view: mean path, uncertainty band, samples and drag gizmos.

Node layout under ``root`` (default ``/skill``)::

    /skill/mean                 spline through the mean positions (N_STEPS points, phase 1 -> 0)
    /skill/band                 point cloud at mean +- 2 std along x, y and z
    /skill/samples/sample_<k>   thin splines of the samples ("Show samples")
    /skill/gizmos/start         transform controls at phase 1
    /skill/gizmos/via_<k>       one per stored via-point strictly between, from phase 1 to 0
    /skill/gizmos/goal          transform controls at phase 0

Gizmos are kept across redraws (only moved) so a drag that just ended is not cut off; each
calls ``on_gizmo(key, drag_phase, position, wxyz)`` on viser's event loop, in event order, so
the callback must only hand the work on (see :class:`app.studio.worker.Worker`).
"""

from __future__ import annotations

import contextlib
import warnings
from collections.abc import Callable
from typing import Any

import numpy as np
import viser

from app.studio.drawing import SkillDrawing

#: ``on_gizmo(key, drag_phase, position (3,), wxyz (4,))``; drag_phase "start" | "update" | "end".
GizmoCallback = Callable[[str, str, np.ndarray, np.ndarray], None]

MEAN_COLOUR = (230, 90, 30)
BAND_COLOUR = (250, 170, 60)
SAMPLE_COLOUR = (120, 120, 140)
GIZMO_SCALE = 0.12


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
        self.band: viser.PointCloudHandle | None = None
        self.samples: list[viser.SplineCatmullRomHandle] = []
        self.gizmos: dict[str, viser.TransformControlsHandle] = {}
        self.drawing: SkillDrawing | None = None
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
            band = (np.zeros((0, 3)) if drawing.band is None else drawing.band).astype(np.float32)
            if self.band is None:
                self.band = self.scene.add_point_cloud(
                    f"{self.root}/band", band, BAND_COLOUR, point_size=0.004, point_shape="circle"
                )
            else:
                self.band.points = band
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

    def clear(self) -> None:
        """Remove every node of the skill."""
        with self._atomic():
            self.drawing = None
            self._clear_paths()
            for key in list(self.gizmos):
                self._remove(self.gizmos.pop(key))

    # ------------------------------------------------------------------ internals
    def _clear_paths(self) -> None:
        self._remove(self.mean)
        self._remove(self.band)
        self.mean = self.band = None
        self._set_samples([])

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
                self._remove(self.gizmos.pop(key))
            self._style = style
        wanted = {h.key: h for h in handles}
        for key in [k for k in self.gizmos if k not in wanted]:
            self._remove(self.gizmos.pop(key))
        for key, handle in wanted.items():
            gizmo = self.gizmos.get(key)
            if gizmo is None:
                self.gizmos[key] = self._add_gizmo(key, drawing, handle.position, handle.wxyz)
            else:
                gizmo.position = handle.position
                gizmo.wxyz = handle.wxyz

    def _add_gizmo(
        self, key: str, drawing: SkillDrawing, position: np.ndarray, wxyz: np.ndarray
    ) -> viser.TransformControlsHandle:
        planar = drawing.kind != "taskspace" and drawing.n_dims == 2
        gizmo = self.scene.add_transform_controls(
            f"{self.root}/gizmos/{key}",
            scale=GIZMO_SCALE,
            disable_rotations=drawing.kind != "taskspace",
            active_axes=(True, True, not planar),
            depth_test=False,
            position=position,
            wxyz=wxyz,
        )
        callback = self._on_gizmo

        async def on_update(event: viser.TransformControlsEvent) -> None:
            callback(key, event.phase, np.array(event.target.position), np.array(event.target.wxyz))

        gizmo.on_update(on_update)
        return gizmo

    @staticmethod
    def _remove(handle: Any) -> None:
        if handle is not None:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                handle.remove()
