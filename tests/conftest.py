"""Fixtures shared across the test folders: fresh databases of both kinds the store supports,
and a real Ray head with a backend connected to it."""

from __future__ import annotations

import itertools
import os
from collections.abc import Callable, Iterator
from pathlib import Path

import pytest

from app.batch import RayCluster
from app.bench.cluster import INSTALL_HINT, Cluster, binaries
from tests.support.ray_head import HEAD_ENV, ray_head

os.environ.update(HEAD_ENV)  # before anything imports ray (see tests/support/ray_head.py)

#: ``make_database()``: the location of a new, empty database (an SQLite file or a PostgreSQL URL).
MakeDatabase = Callable[[], "str | Path"]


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


@pytest.fixture(scope="session")
def postgres() -> Iterator[Cluster]:
    """A PostgreSQL cluster of this test process (each xdist worker starts its own)."""
    bin_dir = binaries()
    if bin_dir is None:
        pytest.skip(INSTALL_HINT)
    cluster = Cluster(bin_dir)
    yield cluster
    cluster.stop()


@pytest.fixture(params=["sqlite", "postgresql"])
def make_database(request: pytest.FixtureRequest, tmp_path: Path) -> MakeDatabase:
    """New empty databases of one kind: SQLite files in ``tmp_path``, or databases of :func:`postgres`
    (dropped when the test ends)."""
    if request.param == "postgresql":
        cluster: Cluster = request.getfixturevalue("postgres")
        made: list[str] = []

        def make() -> str:
            made.append(cluster.create())
            return made[-1]

        def drop() -> None:  # after the fixtures using them have closed their stores
            for url in made:
                cluster.drop(url)

        request.addfinalizer(drop)
        return make
    files = (tmp_path / f"studio{index}.sqlite3" for index in itertools.count())
    return lambda: next(files)


@pytest.fixture
def database(make_database: MakeDatabase) -> str | Path:
    """One new empty database (an SQLite file or a PostgreSQL URL): the tests run on both."""
    return make_database()
