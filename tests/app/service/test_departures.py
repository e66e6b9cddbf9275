"""Asking for a demonstration when via-points bend a skill too far (thesis 6.2.1), in the service."""

from __future__ import annotations

import numpy as np
import pytest

from app.service import Studio
from app.service.departures import ASK_FOR_DEMONSTRATION_AT
from app.skills import ViaPointRecord

PHASE = 0.5


def demo(offset: float, n: int = 90) -> tuple[np.ndarray, np.ndarray]:
    t = np.linspace(0.0, 1.5, n)
    s = t / t[-1]
    return t, np.column_stack([s, (1.0 + offset) * np.sin(np.pi * s), s**2])


@pytest.fixture
def skill(studio: Studio) -> int:
    view = studio.skills.create("arc", {"kind": "position", "n_dims": 3, "n_kernels": 10})
    studio.skills.add_demonstrations(view.id, [(f"d{k}", *demo(0.05 * k)) for k in range(-2, 3)])
    studio.skills.fit(view.id)
    return view.id


def test_edits_pushing_a_via_point_away_raise_the_departure_until_the_prompt_appears(studio, skill):
    before = studio.skills.generate(skill, 51).departure
    assert before is not None and before.peak_sigma == 0.0 and not before.ask_for_demonstration
    at = studio.skills.generate(skill, 101)
    mean, std = at.mean[50], at.std[50]
    view = studio.skills.add_via_point(skill, ViaPointRecord(PHASE, position=tuple(mean)))
    peaks, asks = [], []
    for sigmas in (0.5, 1.0, 2.0, 2.5, 3.0, 3.5, 5.0):  # one stored edit each, as drags end
        moved = mean + sigmas * std[1] * np.array([0.0, 1.0, 0.0])
        studio.skills.update_via_point(skill, view.id, position=tuple(float(v) for v in moved))
        found = studio.skills.generate(skill, 51).departure
        assert found is not None and found.threshold == ASK_FOR_DEMONSTRATION_AT
        peaks.append(found.peak_sigma)
        asks.append(found.ask_for_demonstration)
    assert np.all(np.diff(peaks) > 0), peaks
    first = asks.index(True)
    assert not any(asks[:first]) and all(asks[first:])  # from the first edit at the threshold on
    assert peaks[first - 1] < ASK_FOR_DEMONSTRATION_AT <= peaks[first]
    assert peaks[0] == pytest.approx(0.5, rel=0.05)  # conditioning: the via-point's own distance


def test_undo_returns_the_departure_of_the_earlier_revision_and_generate_sizes_share_it(studio, skill):
    mean = studio.skills.generate(skill, 101).mean[50]
    studio.skills.add_via_point(
        skill, ViaPointRecord(PHASE, position=tuple(mean + np.array([0.0, 0.02, 0.0])))
    )
    near = studio.skills.generate(skill, 51).departure
    studio.skills.add_via_point(
        skill, ViaPointRecord(PHASE, position=tuple(mean + np.array([0.0, 0.5, 0.0])))
    )
    far = studio.skills.generate(skill, 51).departure
    assert far.ask_for_demonstration and not near.ask_for_demonstration
    assert studio.skills.generate(skill, 7).departure == far  # measured on its own grid, not n_steps'
    studio.skills.undo(skill)
    assert studio.skills.generate(skill, 51).departure == near


def test_a_drag_preview_reports_the_departure_the_stored_change_will_have(studio, skill):
    at = studio.skills.generate(skill, 101)
    record = ViaPointRecord(PHASE, position=tuple(at.mean[50] + 4.0 * at.std[50] * np.array([0.0, 1.0, 0.0])))
    _, live = studio.skills.drag_preview(skill, record, 101)
    studio.skills.end_preview(skill)
    studio.skills.add_via_point(skill, record)
    stored = studio.skills.generate(skill, 11).departure
    assert live == stored and live.ask_for_demonstration
    goal = ViaPointRecord(0.0, position=tuple(at.mean[-1] + 0.1))
    assert studio.skills.drag_preview(skill, goal, 101)[1] is None
