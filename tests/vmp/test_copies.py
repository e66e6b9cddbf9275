"""Copies of a VMP: independent in what they answer, sharing what does not depend on values."""

from __future__ import annotations

import copy
import multiprocessing
import threading
from concurrent.futures import ProcessPoolExecutor

import numpy as np

from tests.vmp.conftest import wavy_demos
from vmp.viapoint import ViaPoint
from vmp.vmp import VMP

X = np.linspace(1.0, 0.0, 101)


def fitted() -> VMP:
    return VMP(2, n_kernels=12).fit(wavy_demos(6, independent=True))


def test_a_copy_re_plans_on_the_frame_its_original_built() -> None:
    original = fitted()
    original.add_via_point(ViaPoint(0.5, original.mean([0.5])[0] + 0.01))
    clone = copy.deepcopy(original)
    clone.add_via_point(ViaPoint(0.5, original.mean([0.5])[0] - 0.02))  # same phase and mode, new value
    assert clone._compiled().frame is original._compiled().frame  # no design, prior or solve anew
    fresh = fitted()
    fresh.add_via_point(ViaPoint(0.5, original.mean([0.5])[0] - 0.02))
    np.testing.assert_array_equal(clone.mean(X), fresh.mean(X))
    np.testing.assert_array_equal(clone.std(X), fresh.std(X))


def test_a_copy_changes_nothing_of_its_original() -> None:
    original = fitted()
    before = original.mean(X), original.std(X)
    clone = copy.deepcopy(original)
    clone.add_via_point(ViaPoint(0.3, clone.mean([0.3])[0] + 0.5))
    clone.fit(wavy_demos(6, seed=3, independent=True))  # a new distribution: caches of its own
    clone.mean(X)
    np.testing.assert_array_equal(original.mean(X), before[0])
    np.testing.assert_array_equal(original.std(X), before[1])
    assert original.via_points == []


def test_copies_evaluated_in_threads_at_once_give_each_its_own_answer() -> None:
    original = fitted()
    values = [original.mean([0.4])[0] + offset for offset in np.linspace(-0.05, 0.05, 8)]
    expected = []
    for value in values:
        alone = fitted()
        alone.add_via_point(ViaPoint(0.4, value))
        expected.append(alone.mean(X))
    results: list[np.ndarray | None] = [None] * len(values)

    def re_plan(i: int) -> None:
        clone = copy.deepcopy(original)
        for _ in range(20):
            clone.add_via_point(ViaPoint(0.4, values[i]))
            results[i] = clone.mean(X)

    threads = [threading.Thread(target=re_plan, args=(i,)) for i in range(len(values))]
    for thread in threads:
        thread.start()
    for thread in threads:
        thread.join()
    for result, wanted in zip(results, expected, strict=True):
        np.testing.assert_allclose(result, wanted, rtol=0, atol=1e-12)


def _cached_frames_and_mean(model: VMP) -> tuple[int, np.ndarray]:
    """In a worker: how many frames the received model brought, and its mean."""
    return len(model._frames), model.mean(X)


def test_a_vmp_sent_to_a_worker_process_arrives_without_its_caches_and_answers_the_same() -> None:
    original = fitted()
    original.add_via_point(ViaPoint(0.5, original.mean([0.5])[0] + 0.01))
    expected = original.mean(X)
    assert len(original._frames) > 0
    with ProcessPoolExecutor(max_workers=1, mp_context=multiprocessing.get_context("spawn")) as pool:
        frames, mean = pool.submit(_cached_frames_and_mean, original).result()
    assert frames == 0
    np.testing.assert_array_equal(mean, expected)
