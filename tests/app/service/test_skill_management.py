"""Managing skills and demonstrations in the service: duplicate, exclude, delete, a fit as a revision."""

from __future__ import annotations

import numpy as np
import pytest

from app.errors import ConflictError, NotFoundError
from app.service import Studio
from app.skills import ViaPointRecord
from app.store import Store
from vmp.exceptions import ConfigError


def demo(offset: float = 0.0, n: int = 60, duration: float = 1.5) -> tuple[np.ndarray, np.ndarray]:
    t = np.linspace(0.0, duration, n)
    s = t / t[-1]
    return t, np.column_stack([s, np.sin(np.pi * s) + offset])


@pytest.fixture
def skill(studio: Studio) -> int:
    """A fitted 2-D skill of three demonstrations (offsets 0, 0.2, 0.4) with one via-point."""
    view = studio.skills.create("path", {"kind": "position", "n_dims": 2, "n_kernels": 8})
    studio.skills.add_demonstrations(view.id, [(f"d{k}", *demo(0.2 * k)) for k in range(3)])
    studio.skills.fit(view.id)
    studio.skills.add_via_point(view.id, ViaPointRecord(0.5, position=(0.5, 1.5)))
    return view.id


def model_state(studio: Studio, skill_id: int) -> tuple:
    """What a fit or an undo may change: the fitted parameters, the via-points and the mean."""
    model = studio.skills.model(skill_id).to_dict()
    return (
        model,
        studio.skills.via_points(skill_id),
        studio.skills.generate(skill_id, 21).mean.tolist(),
    )


def test_undo_of_a_fit_restores_the_weights_and_via_points_and_redo_refits(studio, skill):
    before = model_state(studio, skill)
    revision = studio.skills.get(skill).revision
    first = studio.skills.demonstrations(skill)[0]
    studio.skills.set_excluded(skill, first.id, True)
    studio.skills.fit(skill)
    after = model_state(studio, skill)
    assert after[0] != before[0] and after[1] == before[1]  # new weights, the same via-points
    assert studio.skills.get(skill).revision == revision + 1

    studio.skills.undo(skill)
    assert model_state(studio, skill) == before
    assert studio.skills.get(skill).revision == revision
    studio.skills.redo(skill)
    assert model_state(studio, skill) == after


def test_undo_of_a_fit_survives_a_restart(tmp_path):
    store = Store(tmp_path / "s.db")
    studio = Studio(store, simulate=False)
    skill = studio.skills.create("path", {"kind": "position", "n_dims": 2, "n_kernels": 8}).id
    studio.skills.add_demonstrations(skill, [("a", *demo()), ("b", *demo(0.3))])
    studio.skills.fit(skill)
    before = model_state(studio, skill)
    studio.skills.add_demonstrations(skill, [("c", *demo(0.9))])
    studio.skills.fit(skill)
    studio.skills.undo(skill)
    studio.close()
    store.close()
    store = Store(tmp_path / "s.db")
    again = Studio(store, simulate=False)
    try:
        assert model_state(again, skill) == before
    finally:
        again.close()
        store.close()


def test_a_first_fit_is_not_undoable(studio):
    skill = studio.skills.create("new", {"kind": "position", "n_dims": 2, "n_kernels": 8}).id
    studio.skills.add_demonstrations(skill, [("a", *demo())])
    studio.skills.fit(skill)
    assert studio.skills.get(skill).revision == 0
    with pytest.raises(ConflictError, match="nothing to undo"):
        studio.skills.undo(skill)
    assert studio.skills.get(skill).fitted


def test_undo_of_a_via_point_change_after_a_fit_keeps_the_new_weights(studio, skill):
    studio.skills.add_demonstrations(skill, [("far", *demo(1.0))])
    studio.skills.fit(skill)
    fitted = model_state(studio, skill)
    studio.skills.add_via_point(skill, ViaPointRecord(0.25, position=(0.7, 0.1)))
    studio.skills.undo(skill)
    assert model_state(studio, skill) == fitted


def test_an_excluded_demonstration_is_left_out_of_the_fit(studio, skill):
    demos = studio.skills.demonstrations(skill)
    view = studio.skills.set_excluded(skill, demos[2].id, True)
    assert view.excluded and [d.excluded for d in studio.skills.demonstrations(skill)] == [False, False, True]
    studio.skills.fit(skill)
    without = studio.skills.generate(skill, 21).mean

    reference = studio.skills.create("two", {"kind": "position", "n_dims": 2, "n_kernels": 8}).id
    studio.skills.add_demonstrations(reference, [("d0", *demo(0.0)), ("d1", *demo(0.2))])
    studio.skills.fit(reference)
    studio.skills.add_via_point(reference, ViaPointRecord(0.5, position=(0.5, 1.5)))
    np.testing.assert_allclose(without, studio.skills.generate(reference, 21).mean, atol=1e-12)

    studio.skills.set_excluded(skill, demos[2].id, False)
    assert not studio.skills.demonstrations(skill)[2].excluded


def test_all_demonstrations_excluded_is_a_conflict_that_changes_nothing(studio, skill):
    before = model_state(studio, skill)
    for d in studio.skills.demonstrations(skill):
        studio.skills.set_excluded(skill, d.id, True)
    with pytest.raises(ConflictError, match="all its demonstrations are excluded"):
        studio.skills.fit(skill)
    assert model_state(studio, skill) == before


def test_bad_exclusions_are_refused(studio, skill):
    demo_id = studio.skills.demonstrations(skill)[0].id
    with pytest.raises(ConfigError, match="excluded must be true or false, got 'yes'"):
        studio.skills.set_excluded(skill, demo_id, "yes")  # type: ignore[arg-type]
    with pytest.raises(NotFoundError, match=f"skill {skill} has no demonstration with id 999"):
        studio.skills.set_excluded(skill, 999, True)
    assert not studio.skills.demonstrations(skill)[0].excluded


def test_deleting_a_demonstration_leaves_the_model_until_the_next_fit(studio, skill):
    before = model_state(studio, skill)
    demos = studio.skills.demonstrations(skill)
    studio.skills.delete_demonstration(skill, demos[0].id)
    assert [d.id for d in studio.skills.demonstrations(skill)] == [d.id for d in demos[1:]]
    assert model_state(studio, skill) == before
    with pytest.raises(NotFoundError, match=f"no demonstration with id {demos[0].id}"):
        studio.skills.delete_demonstration(skill, demos[0].id)


def test_duplicate_copies_model_demonstrations_and_via_points_under_new_ids(studio, skill):
    studio.skills.set_excluded(skill, studio.skills.demonstrations(skill)[1].id, True)
    copy = studio.skills.duplicate(skill, "path copy")
    original = studio.skills.get(skill)
    assert (copy.name, copy.kind, copy.config, copy.fitted) == (
        "path copy",
        "position",
        original.config,
        True,
    )
    assert (copy.n_demonstrations, copy.n_via_points, copy.revision) == (3, 1, 1)
    assert model_state(studio, copy.id)[0] == model_state(studio, skill)[0]
    assert model_state(studio, copy.id)[2] == model_state(studio, skill)[2]
    points, copied = studio.skills.via_points(skill), studio.skills.via_points(copy.id)
    assert [p.record for p in copied] == [p.record for p in points]
    assert {p.id for p in copied}.isdisjoint(p.id for p in points)
    pairs = zip(studio.skills.demonstrations(skill), studio.skills.demonstrations(copy.id), strict=True)
    for a, b in pairs:
        assert (a.name, a.n_steps, a.excluded) == (b.name, b.n_steps, b.excluded) and a.id != b.id
        np.testing.assert_array_equal(
            studio.skills.demonstration(skill, a.id).values, studio.skills.demonstration(copy.id, b.id).values
        )

    studio.skills.add_via_point(copy.id, ViaPointRecord(0.2, position=(0.9, 0.2)))  # the copy changes alone
    assert studio.skills.via_points(skill) == points
    studio.skills.undo(copy.id)
    assert [p.record for p in studio.skills.via_points(copy.id)] == [p.record for p in points]
    studio.skills.delete(skill)
    assert studio.skills.get(copy.id).n_demonstrations == 3


def test_duplicate_refuses_a_taken_name_and_an_unknown_skill(studio, skill):
    with pytest.raises(ConflictError, match="a skill named 'path' exists already"):
        studio.skills.duplicate(skill, "path")
    with pytest.raises(NotFoundError, match="no skill with id 99"):
        studio.skills.duplicate(99, "other")
    assert [s.name for s in studio.skills.all()] == ["path"]
