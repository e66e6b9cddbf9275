"""The service layer on a real SQLite store: skills, demonstrations, via-points, undo/redo."""

from __future__ import annotations

import numpy as np
import pytest

from app.errors import ConflictError, NotFoundError
from app.service import Studio
from app.service.views import SkillView
from app.skills import ViaPointRecord
from app.store import Store
from vmp.exceptions import ConfigError, ShapeError, ViaPointError


def demo(n: int = 80, offset: float = 0.0) -> tuple[np.ndarray, np.ndarray]:
    t = np.linspace(0.0, 1.5, n)
    s = t / t[-1]
    return t, np.column_stack([s, np.sin(np.pi * s) + offset, s**2])


@pytest.fixture
def skill(studio):
    view = studio.skills.create("curve", {"kind": "position", "n_dims": 3, "n_kernels": 10})
    studio.skills.add_demonstrations(view.id, [("a", *demo()), ("b", *demo(offset=0.1))])
    studio.skills.fit(view.id)
    return view.id


def state(studio: Studio, skill_id: int) -> tuple:
    return (
        studio.skills.get(skill_id).revision,
        studio.skills.via_points(skill_id),
        studio.skills.generate(skill_id, 11).mean.tolist(),
    )


def test_fit_learns_the_demos_mean_and_generate_passes_through_a_via_point(studio, skill):
    mean = np.array(studio.skills.generate(skill, 101).mean)
    expected = 0.5 * (demo()[1] + demo(offset=0.1)[1])
    assert np.abs(mean[[0, -1]] - expected[[0, -1]]).max() < 1e-9
    studio.skills.add_via_point(skill, ViaPointRecord(0.5, position=(0.4, 2.0, 0.3)))
    result = studio.skills.generate(skill, 101, n_samples=3, seed=1)
    assert np.allclose(result.mean[50], [0.4, 2.0, 0.3], atol=1e-9)
    assert np.allclose(result.samples[:, 50], [0.4, 2.0, 0.3], atol=1e-9)  # hard: every sample


def test_rejected_requests_change_nothing(studio, skill):
    studio.skills.add_via_point(skill, ViaPointRecord(0.3, position=(0.5, 0.5, 0.5)))
    before = state(studio, skill)
    with pytest.raises(ShapeError, match="3 numbers"):
        studio.skills.add_via_point(skill, ViaPointRecord(0.6, position=(0.1, 0.2)))
    with pytest.raises(ViaPointError, match="taskspace"):
        studio.skills.add_via_point(skill, ViaPointRecord(0.6, position=(0, 0, 0), orientation=(1, 0, 0, 0)))
    with pytest.raises(ViaPointError, match=r"phase must be in \[0, 1\]"):
        ViaPointRecord(1.5, position=(0, 0, 0))
    with pytest.raises(ShapeError, match="3 columns"):
        studio.skills.add_demonstrations(skill, [("ok", *demo()), ("bad", np.arange(3.0), np.zeros((3, 2)))])
    with pytest.raises(NotFoundError, match="no via-point with id 999"):
        studio.skills.update_via_point(skill, 999, phase=0.2)
    with pytest.raises(ConflictError, match="exists already"):
        studio.skills.create("curve", {"kind": "position", "n_dims": 3})
    with pytest.raises(ConfigError, match="unknown skill config keys"):
        studio.skills.create("other", {"kind": "position", "colour": "red"})
    assert state(studio, skill) == before
    assert len(studio.skills.demonstrations(skill)) == 2
    assert [s.name for s in studio.skills.all()] == ["curve"]


def test_undo_and_redo_walk_the_revisions(studio, skill):
    first = studio.skills.add_via_point(skill, ViaPointRecord(0.7, position=(0.1, 0.1, 0.1)))
    studio.skills.add_via_point(skill, ViaPointRecord(0.3, position=(0.2, 0.2, 0.2)))
    studio.skills.update_via_point(skill, first.id, phase=0.6)
    phases = lambda: [p.phase for p in studio.skills.via_points(skill)]  # noqa: E731
    assert phases() == [0.6, 0.3]
    studio.skills.undo(skill)
    assert phases() == [0.7, 0.3]
    studio.skills.undo(skill)
    studio.skills.undo(skill)
    assert phases() == []
    with pytest.raises(ConflictError, match="nothing to undo"):
        studio.skills.undo(skill)
    studio.skills.redo(skill)
    assert phases() == [0.7]
    mean = np.array(studio.skills.generate(skill, 11).mean)
    assert np.allclose(mean[3], [0.1, 0.1, 0.1], atol=1e-9)  # the model follows the revision
    studio.skills.delete_via_point(skill, studio.skills.via_points(skill)[0].id)  # drops the redo tail
    with pytest.raises(ConflictError, match="nothing to redo"):
        studio.skills.redo(skill)


def test_preview_replans_without_storing(studio, skill):
    before = state(studio, skill)
    mean = studio.skills.preview(
        skill, ViaPointRecord(0.5, position=(1.0, 1.0, 1.0), source="drag"), n_steps=101
    )
    assert np.allclose(mean[50], 1.0, atol=1e-9)
    studio.skills.end_preview(skill)
    assert state(studio, skill) == before


def test_changes_are_published_and_survive_a_restart(tmp_path):
    events: list[tuple[str, dict]] = []
    store = Store(tmp_path / "s.db")
    studio = Studio(store, simulate=False)
    studio.subscribe(lambda topic, payload: events.append((topic, payload)))
    skill = studio.skills.create("s", {"kind": "position", "n_dims": 3, "n_kernels": 8}).id
    studio.skills.add_demonstrations(skill, [("a", *demo())])
    studio.skills.fit(skill)
    studio.skills.add_via_point(skill, ViaPointRecord(0.4, position=(0.3, 0.3, 0.3), position_sigma=0.01))
    expected = studio.skills.generate(skill, 21, n_samples=2, seed=3).samples
    studio.close()
    store.close()
    assert ("skills", {"id": skill}) in events and ("skill", {"id": skill}) in events
    store = Store(tmp_path / "s.db")
    again = Studio(store, simulate=False)
    try:
        np.testing.assert_array_equal(again.skills.generate(skill, 21, n_samples=2, seed=3).samples, expected)
        assert again.skills.via_points(skill)[0].position_sigma == 0.01
    finally:
        again.close()
        store.close()


def test_fit_without_demos_and_generate_before_fit_are_conflicts(studio):
    skill = studio.skills.create("empty", {"kind": "taskspace"}).id
    with pytest.raises(ConflictError, match="no demonstrations"):
        studio.skills.fit(skill)
    with pytest.raises(ConflictError, match="not fitted"):
        studio.skills.generate(skill)


def test_deleting_a_skill_removes_everything_it_owns(studio, skill):
    studio.skills.add_via_point(skill, ViaPointRecord(0.5, position=(0, 0, 0)))
    studio.skills.delete(skill)
    with pytest.raises(NotFoundError, match=f"no skill with id {skill}"):
        studio.skills.get(skill)
    with pytest.raises(NotFoundError):
        studio.skills.generate(skill)


def fitted_curve(store: Store) -> tuple[Studio, SkillView]:
    """A studio without simulation on ``store`` and a fitted 3-D position skill in it."""
    studio = Studio(store, simulate=False)
    view = studio.skills.create("curve", {"kind": "position", "n_dims": 3, "n_kernels": 10})
    studio.skills.add_demonstrations(view.id, [("a", *demo())])
    studio.skills.fit(view.id)
    return studio, view


def test_via_points_after_changes_match_what_a_new_service_reads(tmp_path):
    store = Store(tmp_path / "s.db")
    first, view = fitted_curve(store)
    kept = first.skills.add_via_point(view.id, ViaPointRecord(0.8, position=(0.1, 0.2, 0.3)))
    moved = first.skills.add_via_point(view.id, ViaPointRecord(0.5, position=(0.4, 0.5, 0.6)))
    first.skills.update_via_point(view.id, moved.id, phase=0.3, position_sigma=0.01)
    first.skills.add_via_point(view.id, ViaPointRecord(0.2, position=(0.7, 0.8, 0.9), mode="conditioning"))
    first.skills.undo(view.id)
    served = (first.skills.via_points(view.id), first.skills.get(view.id).revision)
    first.close()
    second = Studio(store, simulate=False)
    try:
        assert (second.skills.via_points(view.id), second.skills.get(view.id).revision) == served
        assert [p.id for p in served[0]] == [kept.id, moved.id]
        assert served[0][1].phase == 0.3 and served[0][1].position_sigma == 0.01
        assert served[1] == 3
    finally:
        second.close()
        store.close()


def test_cached_via_points_are_the_stored_ones_or_none_until_read(tmp_path):
    store = Store(tmp_path / "s.db")
    first, view = fitted_curve(store)
    assert first.skills.cached_via_points(view.id) is None  # a fit drops them
    added = first.skills.add_via_point(view.id, ViaPointRecord(0.4, position=(0.1, 0.2, 0.3)))
    assert first.skills.cached_via_points(view.id) == [added]
    first.close()
    second = Studio(store, simulate=False)
    try:
        assert second.skills.cached_via_points(view.id) is None
        assert second.skills.cached_via_points(999) is None
        assert second.skills.via_points(view.id) == [added]
        assert second.skills.cached_via_points(view.id) == [added]
    finally:
        second.close()
        store.close()
