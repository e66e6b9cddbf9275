"""The departure of each skill's current via-points from its demonstrations (thesis sec. 6.2.1).

Computed on every re-plan that is stored (each via-point change, undo, redo and fit changes the
skill's generation): :class:`Departures` keeps the latest figure per skill and the demonstrated
band it was measured against. The band depends only on the fitted model and the start and goal,
so dragging intermediate via-points measures against the same band (one mean at 101 phases per
change); a task-space band (with the orientation's standard deviation) takes a few ms to build.
"""

from __future__ import annotations

import threading

from app.service.views import DepartureView
from app.skills import Model
from vmp.departure import Band, demonstrated_band, departure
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
            cached = self._bands.get(skill_id)
        if latest is not None and latest[0] == generation:
            return latest[1]
        ends = _ends(model)
        if cached is not None and cached[0] is base and cached[1] == ends:
            band = cached[2]
        else:
            band = demonstrated_band(model)
        found = departure(model, band)
        view = DepartureView(found.peak, found.phase, found.outside, self.threshold)
        with self._lock:
            self._bands[skill_id] = (base, ends, band)
            self._latest[skill_id] = (generation, view)
        return view

    def forget(self, skill_id: int) -> None:
        """Drop what is kept of a deleted skill."""
        with self._lock:
            self._bands.pop(skill_id, None)
            self._latest.pop(skill_id, None)
