"""Two `vmp-studio serve` processes on one PostgreSQL database: a fit or edit through one is served
by the other at once, and undo through either moves the skill's one history."""

from __future__ import annotations

from collections.abc import Iterator
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import httpx
import pytest

from app.bench.cluster import Cluster
from tests.support.server import start_server

CONFIG = {"kind": "position", "n_dims": 2, "n_kernels": 6}
DEMOS = [
    {
        "name": f"bend {bend}",
        "times": [0.0, 0.5, 1.0, 1.5],
        "values": [[0, 0], [0.2, bend], [0.5, bend], [1, 0]],
    }
    for bend in (0.3, 0.9)
]


@pytest.fixture
def apis(postgres: Cluster, tmp_path: Path) -> Iterator[tuple[httpx.Client, httpx.Client]]:
    """REST clients of two studio processes serving one new database."""
    url = postgres.create()
    first = start_server(url, "--no-seed", log=tmp_path / "first.log")
    try:
        second = start_server(url, "--no-seed", log=tmp_path / "second.log")
        try:
            with (
                httpx.Client(base_url=first.url, timeout=60) as a,
                httpx.Client(base_url=second.url, timeout=60) as b,
            ):
                yield a, b
        finally:
            assert second.stop() == 0
    finally:
        assert first.stop() == 0


def ok(response: httpx.Response, status: int = 200) -> object:
    assert response.status_code == status, response.text
    return response.json()


def served(a: httpx.Client, b: httpx.Client, skill: int) -> object:
    """What both processes serve of the skill (checked equal): revision, via-points, mean."""
    views = [
        (
            ok(api.get(f"/api/skills/{skill}"))["revision"],  # type: ignore[index]
            ok(api.get(f"/api/skills/{skill}/via-points")),
            ok(api.post(f"/api/skills/{skill}/generate", json={"n_steps": 11}))["mean"],  # type: ignore[index]
        )
        for api in (a, b)
    ]
    assert views[0] == views[1]
    return views[0]


def test_two_processes_serve_each_others_fits_edits_and_undos(
    apis: tuple[httpx.Client, httpx.Client],
) -> None:
    a, b = apis
    skill = ok(a.post("/api/skills", json={"name": "shared", "config": CONFIG}), 201)["id"]  # type: ignore[index]
    ok(a.post(f"/api/skills/{skill}/demonstrations", json={"demonstrations": DEMOS}), 201)
    ok(a.post(f"/api/skills/{skill}/fit"))
    fitted = served(a, b, skill)  # both processes have the model cached now
    ok(b.post(f"/api/skills/{skill}/via-points", json={"phase": 0.5, "position": [0.4, 2.0]}), 201)
    edited = served(a, b, skill)
    assert edited != fitted
    ok(a.post(f"/api/skills/{skill}/via-points/undo"))
    assert served(a, b, skill) == fitted
    ok(b.post(f"/api/skills/{skill}/via-points/redo"))
    assert served(a, b, skill) == edited
    demo = ok(b.get(f"/api/skills/{skill}/demonstrations"))[0]["id"]  # type: ignore[index]
    ok(b.patch(f"/api/skills/{skill}/demonstrations/{demo}", json={"excluded": True}))
    ok(b.post(f"/api/skills/{skill}/fit"))  # a re-fit in the second process replaces the first's model
    refit = served(a, b, skill)
    assert refit[2] != edited[2]  # type: ignore[index]
    ok(a.post(f"/api/skills/{skill}/via-points/undo"))
    assert served(a, b, skill) == edited
    revision = edited[0]  # type: ignore[index]

    def move(k: int) -> int:
        point = {"phase": 0.5, "position": [0.4, 1.0 + 0.1 * k]}
        return (a, b)[k % 2].post(f"/api/skills/{skill}/via-points", json=point).status_code

    with ThreadPoolExecutor(4) as pool:
        statuses = list(pool.map(move, range(16)))  # both processes change the skill at once
    assert statuses == [201] * 16
    assert served(a, b, skill)[0] == revision + 16  # type: ignore[index]  # each change is one revision
