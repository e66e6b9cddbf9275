"""map_jobs: one progress bar over a batch as its jobs finish, on either backend."""

from __future__ import annotations

import pytest

from app.batch import Backend, LocalPool, RayCluster
from app.experiments.parallel import map_jobs
from tests.app.batch import jobs


def _check_the_bar(backend: Backend, capsys: pytest.CaptureFixture[str]) -> None:
    """Five jobs, the first the slowest: a fraction per job as it finishes, results in job order."""
    fractions: list[float] = []
    delays = [0.6, 0.0, 0.0, 0.0, 0.0]
    results = map_jobs(jobs.sleep_then_index, delays, range(5), 2, "sleepers", fractions.append, backend)
    assert results == [0, 1, 2, 3, 4]
    assert fractions == [0.2, 0.4, 0.6, 0.8, 1.0]
    assert "sleepers: 5/5 after" in capsys.readouterr().out  # the plain bar off a terminal


def test_the_bar_follows_the_local_pool(capsys: pytest.CaptureFixture[str]) -> None:
    _check_the_bar(LocalPool(), capsys)


def test_the_bar_follows_ray(ray_cluster: RayCluster, capsys: pytest.CaptureFixture[str]) -> None:
    _check_the_bar(ray_cluster, capsys)
