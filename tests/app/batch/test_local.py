"""The local pool: job order, equality across worker counts, errors, torch threads."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from app.batch import BatchError, LocalPool
from tests.app.batch import jobs, torch_jobs

SHARED = np.random.default_rng(0).standard_normal(1000)


@pytest.mark.parametrize("workers", [1, 2])
def test_results_come_in_job_order_bit_for_bit(workers: int) -> None:
    done: list[int] = []
    results = LocalPool().map(jobs.noisy_dot, SHARED, list(range(5)), workers, done.append)
    expected = [jobs.noisy_dot(SHARED, job) for job in range(5)]
    assert all(np.array_equal(r, e) for r, e in zip(results, expected, strict=True))
    assert done == [1] * 5


def test_the_shared_data_is_sent_once_per_worker() -> None:
    jobs.CountedPickles.pickled = 0
    assert LocalPool().map(jobs.count_of, jobs.CountedPickles(), list(range(6)), 2) == list(range(6))
    assert jobs.CountedPickles.pickled == 2


def test_the_pool_hands_results_back_as_they_finish() -> None:
    delays = [1.0, 0.0, 0.0, 0.0]
    order = [index for index, _ in LocalPool().completed(jobs.sleep_then_index, delays, range(4), 2)]
    assert sorted(order) == [0, 1, 2, 3] and order[0] != 0  # the slow first job finishes last


@pytest.mark.parametrize("workers", [1, 2])
def test_a_job_error_propagates_with_its_message(workers: int) -> None:
    with pytest.raises(ValueError, match="job 3 cannot run: bad input"):
        LocalPool().map(jobs.fail_on_three, "bad input", list(range(5)), workers)


def test_torch_runs_on_one_thread_in_every_worker_and_is_restored_here() -> None:
    before = torch.get_num_threads()
    assert LocalPool().map(torch_jobs.torch_threads, None, [0, 1], 2) == [1, 1]
    assert LocalPool().map(torch_jobs.torch_threads, None, [0, 1], 1) == [1, 1]
    assert torch.get_num_threads() == before


def test_a_negative_worker_count_is_refused() -> None:
    with pytest.raises(BatchError, match=r"workers must be >= 0 \(0 = one per CPU\), got -1"):
        LocalPool().map(jobs.noisy_dot, SHARED, [0], -1)
