"""Fixtures of every suite: fresh databases of both kinds the store supports."""

from __future__ import annotations

import itertools
from collections.abc import Callable, Iterator
from pathlib import Path

import pytest

from app.bench.cluster import INSTALL_HINT, Cluster, binaries

#: ``make_database()``: the location of a new, empty database (an SQLite file or a PostgreSQL URL).
MakeDatabase = Callable[[], "str | Path"]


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
