"""The Ray backend on a real head (tests/conftest.py): the local pool's results bit for bit."""

from __future__ import annotations

import numpy as np
import pytest

from app.batch import BatchError, LocalPool, RayCluster
from tests.app.batch import jobs, torch_jobs
from tests.support.ray_head import free_port

SHARED = np.random.default_rng(0).standard_normal(1000)


def test_ray_gives_the_local_results_bit_for_bit_in_job_order(ray_cluster: RayCluster) -> None:
    done: list[int] = []
    on_ray = ray_cluster.map(jobs.noisy_dot, SHARED, list(range(5)), 2, done.append)
    local = LocalPool().map(jobs.noisy_dot, SHARED, list(range(5)), 1)
    assert all(np.array_equal(r, e) for r, e in zip(on_ray, local, strict=True))
    assert done == [1] * 5


def test_ray_hands_results_back_as_they_finish(ray_cluster: RayCluster) -> None:
    delays = [1.0, 0.0, 0.0, 0.0]
    order = [index for index, _ in ray_cluster.completed(jobs.sleep_then_index, delays, range(4), 2)]
    assert sorted(order) == [0, 1, 2, 3] and order[0] != 0  # the slow first job finishes last
    assert ray_cluster.map(jobs.sleep_then_index, delays, list(range(4))) == [0, 1, 2, 3]


def test_the_shared_data_is_sent_once_per_batch_not_per_task(ray_cluster: RayCluster) -> None:
    jobs.CountedPickles.pickled = 0
    assert ray_cluster.map(jobs.count_of, jobs.CountedPickles(), list(range(6))) == list(range(6))
    assert jobs.CountedPickles.pickled == 1  # ray.put once; the six tasks read it from the store


def test_a_task_error_propagates_with_its_message(ray_cluster: RayCluster) -> None:
    with pytest.raises(ValueError, match="job 3 cannot run: bad input"):
        ray_cluster.map(jobs.fail_on_three, "bad input", list(range(5)))
    assert ray_cluster.map(jobs.fail_on_three, "", [0, 1]) == [0, 1]  # the cluster still serves


def test_torch_runs_on_one_thread_in_every_task(ray_cluster: RayCluster) -> None:
    assert ray_cluster.map(torch_jobs.torch_threads, None, [0, 1, 2]) == [1, 1, 1]


def test_describe_names_the_address_and_the_cluster_cpus(ray_cluster: RayCluster, ray_address: str) -> None:
    assert ray_cluster.describe() == f"Ray at {ray_address} (2 CPUs)"


def test_a_silent_address_fails_at_once_by_name() -> None:
    address = f"127.0.0.1:{free_port()}"
    with pytest.raises(BatchError, match=f"no Ray cluster answers at '{address}'.*ray start --head"):
        RayCluster(address).connect()


@pytest.mark.parametrize("address", ["localhost", "10.0.0.1:port", ":6379", "ray://host:70000"])
def test_a_malformed_address_is_refused_with_the_forms_allowed(address: str) -> None:
    with pytest.raises(BatchError, match=rf"a Ray address is HOST:PORT .* or auto; got '{address}'"):
        RayCluster(address)
