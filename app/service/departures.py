"""The departure of each skill's current via-points from its demonstrations (thesis sec. 6.2.1).

Computed on every re-plan that is stored (each via-point change, undo, redo and fit changes the
skill's generation): :class:`Departures` keeps the latest figure per skill and the demonstrated
band it was measured against. The band depends only on the fitted model and the start and goal,
so dragging intermediate via-points measures against the same band (one mean at 101 phases per
change, and the drag's own preview mean while it moves); a task-space band (with the
orientation's standard deviation) takes a few ms to build.
"""

from __future__ import annotations

import threading

import numpy as np

from app.service.views import DepartureView
from app.skills import Model
from vmp.departure import Band, demonstrated_band, departure, measure
from vmp.taskspace import TaskSpaceVMP

#: Departure (in the demonstrated band's standard deviations) from which the studio asks for a
#: demonstration: beyond the +-2 sigma band where "auto" conditions a via-point (sec. 3.2.6),
#: and a sigma more.
ASK_FOR_DEMONSTRATION_AT = 3.0


def _ends(model: Model) -> bytes:
    """The start and goal in use, as bytes (the band changes with them)."""
    parts = (model.position, model.orientation) if isinstance(model, TaskSpaceVMP) else (model,)
    return b"".join(part.start.tobytes() + part.goal.tobytes() for part in parts)


class Departures:
    """The latest departure of each skill, by generation, and the band it was measured against.

    Args:
        threshold: :data:`ASK_FOR_DEMONSTRATION_AT` unless given.
    """

    def __init__(self, threshold: float = ASK_FOR_DEMONSTRATION_AT) -> None:
        self.threshold = threshold
        self._lock = threading.Lock()
        self._bands: dict[int, tuple[Model, bytes, Band]] = {}  # by skill: (fitted base, ends, band)
        self._latest: dict[int, tuple[int, DepartureView]] = {}  # by skill: (generation, view)

    def of(self, skill_id: int, generation: int, model: Model, base: Model) -> DepartureView:
        """The departure of ``model`` (the skill at ``generation``; ``base``: its fitted model
        without via-points, which identifies the fit). The caller holds the model's lock."""
        with self._lock:
            latest = self._latest.get(skill_id)
        if latest is not None and latest[0] == generation:
            return latest[1]
        found = departure(model, self.band(skill_id, model, base))
        view = DepartureView(found.peak, found.phase, found.outside, self.threshold)
        with self._lock:
            self._latest[skill_id] = (generation, view)
        return view

    def of_positions(self, skill_id: int, model: Model, base: Model, positions: np.ndarray) -> DepartureView:
        """The departure of a drag's preview: (N_PHASES, k) positions (the first k dimensions of
        the band, from 1 to 0) of ``model`` with a moved intermediate via-point."""
        band = self.band(skill_id, model, base)
        k = positions.shape[1]
        found = measure(positions, Band(band.x, band.mean[:, :k], band.std[:, :k]))
        return DepartureView(found.peak, found.phase, found.outside, self.threshold)

    def band(self, skill_id: int, model: Model, base: Model) -> Band:
        """The demonstrated band of ``model``, kept while its fit (``base``) and ends stay."""
        ends = _ends(model)
        with self._lock:
            cached = self._bands.get(skill_id)
        if cached is not None and cached[0] is base and cached[1] == ends:
            return cached[2]
        band = demonstrated_band(model)
        with self._lock:
            self._bands[skill_id] = (base, ends, band)
        return band

    def forget(self, skill_id: int) -> None:
        """Drop what is kept of a deleted skill."""
        with self._lock:
            self._bands.pop(skill_id, None)
            self._latest.pop(skill_id, None)
