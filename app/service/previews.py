"""Live drag previews: the re-planned mean of a skill with one more via-point, nothing stored."""

from __future__ import annotations

import threading

import numpy as np

from app.skills import Model, ViaPointRecord, add_record, copy_model
from vmp.taskspace import TaskSpaceVMP


class DragPreviews:
    """One private scratch copy of a skill's model per skill being dragged; thread-safe.

    A copy belongs to one version (generation) of the skill's model: when the skill changes,
    :meth:`invalidate` drops it, and a preview of another generation starts a new copy. So
    successive drag updates cost one re-plan each, and nothing else ever sees the copy.
    """

    def __init__(self) -> None:
        self._copies: dict[int, tuple[int, Model]] = {}
        self._lock = threading.Lock()

    def mean(
        self, skill_id: int, generation: int, base: Model, record: ViaPointRecord, phases: np.ndarray
    ) -> np.ndarray:
        """Mean at ``phases`` of ``base`` (generation ``generation``) with ``record`` inserted:
        (n, 3) positions of a task-space skill (a drag moves and draws positions only, so its
        orientation part is never evaluated), (n, d) values of a position skill.

        Raises:
            ViaPointError: ``record`` cannot be met (the scratch copy is dropped).
        """
        with self._lock:
            entry = self._copies.get(skill_id)
            if entry is None or entry[0] != generation:
                entry = self._copies[skill_id] = (generation, copy_model(base))
            scratch = entry[1]
            try:
                add_record(scratch, record)
            except Exception:
                del self._copies[skill_id]
                raise
            return (
                scratch.position.mean(phases) if isinstance(scratch, TaskSpaceVMP) else scratch.mean(phases)
            )

    def invalidate(self, skill_id: int) -> None:
        """Drop the scratch copy of ``skill_id`` (its drag ended or the skill changed)."""
        with self._lock:
            self._copies.pop(skill_id, None)

    def active(self, skill_id: int) -> bool:
        """Whether a scratch copy of ``skill_id`` exists."""
        with self._lock:
            return skill_id in self._copies
