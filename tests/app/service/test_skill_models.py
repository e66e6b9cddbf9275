"""Models behind the skills service: private copies, drag previews, the byte-bounded cache, locking."""

from __future__ import annotations

import threading
from dataclasses import FrozenInstanceError

import numpy as np
import pytest

from app.limits import MAX_SIGMA
from app.service import Studio
from app.service.cache import ByteLRU
from app.service.events import Events
from app.service.skills import Skills
from app.skills import ViaPointRecord
from app.store import Store
from vmp.exceptions import ConfigError, ViaPointError
from vmp.viapoint import ViaPoint


def curve(n: int = 60) -> tuple[np.ndarray, np.ndarray]:
    t = np.linspace(0.0, 1.0, n)
    return t, np.column_stack([t, np.sin(np.pi * t)])


@pytest.fixture
def store(tmp_path):
    store = Store(tmp_path / "s.db")
    yield store
    store.close()


@pytest.fixture
def studio(store):
    studio = Studio(store, simulate=False)
    yield studio
    studio.close()


def fitted(skills: Skills, name: str = "curve") -> int:
    skill = skills.create(name, {"kind": "position", "n_dims": 2, "n_kernels": 8}).id
    skills.add_demonstrations(skill, [("a", *curve())])
    skills.fit(skill)
    return skill


def test_views_are_frozen_and_model_is_a_private_copy(studio):
    skill = fitted(studio.skills)
    view = studio.skills.get(skill)
    with pytest.raises(FrozenInstanceError):
        view.name = "other"  # type: ignore[misc]
    before = studio.skills.generate(skill, 11)
    with pytest.raises(ValueError, match="read-only"):
        before.mean[0, 0] = 5.0
    copy = studio.skills.model(skill)
    copy.add_via_point(ViaPoint(0.5, np.array([9.0, 9.0])))  # changes the copy only
    assert studio.skills.model(skill) is not copy
    np.testing.assert_array_equal(studio.skills.generate(skill, 11).mean, before.mean)
    np.testing.assert_array_equal(studio.skills.mean(skill, before.phase), before.mean)


def test_a_drag_preview_stores_nothing_and_starts_again_after_a_change(studio):
    skill = fitted(studio.skills)
    x = np.linspace(1.0, 0.0, 11)
    before = studio.skills.generate(skill, 11).mean
    dragged = studio.skills.preview(skill, ViaPointRecord(0.5, (0.5, 2.0)), 11)
    np.testing.assert_allclose(dragged[5], [0.5, 2.0], atol=1e-9)
    np.testing.assert_array_equal(studio.skills.generate(skill, 11).mean, before)  # nothing shared
    assert studio.skills.via_points(skill) == []
    # The skill changes meanwhile (e.g. over REST): the preview re-plans from the new model.
    studio.skills.add_via_point(skill, ViaPointRecord(0.2, (0.8, -1.0)))
    both = studio.skills.preview(skill, ViaPointRecord(0.5, (0.5, 2.0)), 11)
    np.testing.assert_allclose(both[[5, 8]], [[0.5, 2.0], [0.8, -1.0]], atol=1e-9)
    studio.skills.end_preview(skill)
    np.testing.assert_allclose(studio.skills.mean(skill, x)[8], [0.8, -1.0], atol=1e-9)
    assert studio.skills.mean(skill, x)[5, 1] != pytest.approx(2.0)


def test_a_task_space_drag_preview_is_the_position_part_of_the_stored_result(studio):
    t = np.linspace(0.0, 1.0, 60)
    half_turn = np.column_stack([np.cos(0.4 * t), np.zeros_like(t), np.zeros_like(t), np.sin(0.4 * t)])
    poses = np.column_stack([0.3 + 0.2 * t, 0.1 * np.sin(np.pi * t), 0.9 + 0.0 * t, half_turn])
    skill = studio.skills.create("pose", {"kind": "taskspace", "n_kernels": 8}).id
    studio.skills.add_demonstrations(skill, [("demo", t, poses)])
    studio.skills.fit(skill)
    record = ViaPointRecord(0.5, (0.45, 0.2, 1.0), source="drag")
    preview = studio.skills.preview(skill, record, 21)
    assert preview.shape == (21, 3)
    np.testing.assert_allclose(preview[10], record.position, atol=1e-9)
    studio.skills.end_preview(skill)
    studio.skills.add_via_point(skill, record)
    stored = studio.skills.generate(skill, 21).mean  # (21, 7) poses
    np.testing.assert_allclose(preview, np.asarray(stored)[:, :3], atol=1e-9)


def test_extreme_via_points_are_refused_by_the_service(studio):
    skill = fitted(studio.skills)
    with pytest.raises(ViaPointError, match=rf"position_sigma must lie in \[0, {MAX_SIGMA:g}\], got 1e\+308"):
        studio.skills.add_via_point(skill, ViaPointRecord(0.5, (0.5, 0.5), position_sigma=1e308))
    with pytest.raises(ViaPointError, match=r"position must lie within \[-1000, 1000\] m, got 1e\+06"):
        studio.skills.add_via_point(skill, ViaPointRecord(0.5, (1e6, 0.5)))
    assert studio.skills.via_points(skill) == []


def test_the_output_ceiling_is_checked_by_the_service(studio):
    skill = fitted(studio.skills)
    with pytest.raises(ConfigError, match=r"10000 \* 101 \* 2 = 2020000 numbers"):
        studio.skills.generate(skill, 10_000, n_samples=100)


def test_the_trajectory_cache_never_exceeds_its_byte_budget(store):
    one = 8 * (2 * 101 + (2 + 5) * 101 * 2)  # float64 phase, time; mean, std and 5 samples in 2-D
    skills = Skills(store, Events(), cache_bytes=3 * one)
    skill = fitted(skills)
    for seed in range(20):
        result = skills.generate(skill, 101, n_samples=5, seed=seed)
        assert result.nbytes == one and skills.cached_bytes <= 3 * one
    assert 2 * one <= skills.cached_bytes <= 3 * one  # full: the most recent are kept
    assert skills.generate(skill, 101, n_samples=5, seed=19) is result  # a hit
    skills.add_via_point(skill, ViaPointRecord(0.5, (0.5, 0.5)))
    assert skills.cached_bytes == 0  # a change drops the skill's trajectories


def test_byte_lru_evicts_least_recently_used_and_skips_oversized_values():
    cache: ByteLRU[str, bytes] = ByteLRU(10, len)
    cache.put("a", b"1234")
    cache.put("b", b"1234")
    assert cache.get("a") == b"1234"  # now the most recent
    cache.put("c", b"1234")  # 12 bytes: "b" goes
    assert (cache.get("b"), cache.get("a"), cache.get("c"), cache.bytes) == (None, b"1234", b"1234", 8)
    cache.put("huge", b"x" * 11)
    assert cache.get("huge") is None and cache.bytes == 8


def test_a_long_evaluation_of_one_skill_does_not_hold_up_another(studio):
    busy, other = fitted(studio.skills, "busy"), fitted(studio.skills, "other")
    studio.skills.generate(busy, 5)
    snapshot = studio.skills._snapshot(busy)
    order: list[str] = []
    with snapshot.lock:  # as a long generate on "busy" holds it
        waiting = threading.Thread(target=lambda: (studio.skills.generate(busy, 50), order.append("busy")))
        waiting.start()
        small = threading.Thread(target=lambda: (studio.skills.generate(other, 50), order.append("other")))
        small.start()
        small.join(timeout=10.0)
        assert order == ["other"]  # finished while "busy" was still computing
        edit = threading.Thread(
            target=lambda: (
                studio.skills.add_via_point(other, ViaPointRecord(0.5, (0.5, 0.5))),
                order.append("edit"),
            )
        )
        edit.start()
        edit.join(timeout=10.0)
        assert order == ["other", "edit"]
        assert waiting.is_alive()
    waiting.join(timeout=10.0)
    assert order == ["other", "edit", "busy"]
