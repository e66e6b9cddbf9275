"""Fixtures shared across the test folders: a real Ray head and a backend connected to it."""

from __future__ import annotations

import os
from collections.abc import Iterator

import pytest

from app.batch import RayCluster
from tests.support.ray_head import HEAD_ENV, ray_head

os.environ.update(HEAD_ENV)  # before anything imports ray (see tests/support/ray_head.py)


def pytest_collection_modifyitems(items: list[pytest.Item]) -> None:
    """Tests on the Ray head go to one xdist worker (``--dist loadgroup``), so one head starts."""
    for item in items:
        if "ray_address" in getattr(item, "fixturenames", ()):
            item.add_marker(pytest.mark.xdist_group("ray"))


@pytest.fixture(scope="session")
def ray_address() -> Iterator[str]:
    """The address of a Ray head with 2 CPUs on loopback, started once per test process."""
    with ray_head(num_cpus=2) as address:
        yield address


@pytest.fixture(scope="session")
def ray_cluster(ray_address: str) -> Iterator[RayCluster]:
    """A Ray backend connected to :func:`ray_address` for the whole session (disconnected at its end)."""
    with RayCluster(ray_address) as cluster:
        yield cluster
