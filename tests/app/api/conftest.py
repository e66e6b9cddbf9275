"""The real app over a fresh database per test, driven through FastAPI's TestClient: every test
runs on an SQLite file and on a PostgreSQL database (:func:`tests.conftest.make_database`).

``client`` runs without the live simulation (a simulation with ``realtime=False`` steps flat out
in its thread and would slow every other test); ``sim_client`` runs the whole app as
``vmp-studio serve`` does (minus the 3D studio). Both enter the TestClient as a context manager,
so the app's lifespan opens and closes the store and the studio.
"""

from __future__ import annotations

import time
import warnings
from collections.abc import Callable, Iterator
from typing import Any

import numpy as np
import pytest

with warnings.catch_warnings():
    warnings.simplefilter("ignore", UserWarning)  # starlette's TestClient would rather use httpx2
    from fastapi.testclient import TestClient

from app.main import create_app
from app.settings import Settings
from tests.conftest import MakeDatabase

MakeClient = Callable[..., TestClient]

#: Settings of every test app, as the tests of the API are specified.
BASE = {"seed_examples": False, "viser_port": None, "realtime": False, "scene": "reach"}

#: A 2-D position skill small enough to fit in a few milliseconds.
POSITION_CONFIG = {"kind": "position", "n_dims": 2, "n_kernels": 5, "elementary": "linear"}


@pytest.fixture
def make_client(make_database: MakeDatabase) -> Iterator[MakeClient]:
    """``make_client(**settings)``: a started app on a new database (its lifespan runs until the
    test ends)."""
    clients: list[TestClient] = []

    def make(**overrides: Any) -> TestClient:
        settings = Settings(**{**BASE, "db": make_database(), **overrides})
        client = TestClient(create_app(settings))
        client.__enter__()
        clients.append(client)
        return client

    yield make
    for client in reversed(clients):
        client.__exit__(None, None, None)


@pytest.fixture
def client(make_client: MakeClient) -> TestClient:
    """The app without the live simulation."""
    return make_client(simulate=False)


@pytest.fixture
def sim_client(make_client: MakeClient) -> TestClient:
    """The app with the live simulation (``realtime=False``: it runs as fast as it can)."""
    return make_client()


# ---------------------------------------------------------------------- helpers
def ok(response: Any, status: int = 200) -> Any:
    """The response's JSON after checking its status (the body is shown when it differs)."""
    assert response.status_code == status, (response.status_code, response.text)
    return response.json() if response.content else None


def create_skill(client: TestClient, name: str = "path", **config: Any) -> dict[str, Any]:
    """A new skill (a 2-D position skill unless ``config`` says otherwise)."""
    body = {"name": name, "config": {**POSITION_CONFIG, **config}}
    return ok(client.post("/api/skills", json=body), 201)


def position_demo(name: str = "demo", bend: float = 1.0, n: int = 40) -> dict[str, Any]:
    """A smooth 2-D demonstration over 1 s: x from 0 to 1, y bulging by ``bend``."""
    t = np.linspace(0.0, 1.0, n)
    values = np.stack([t, bend * np.sin(np.pi * t)], axis=1)
    return {"name": name, "times": t.tolist(), "values": values.tolist()}


def fitted_position_skill(
    client: TestClient, name: str = "path", bends: tuple[float, ...] = (1.0,)
) -> dict[str, Any]:
    """A fitted 2-D position skill with one demonstration per bend."""
    skill = create_skill(client, name)
    demos = [position_demo(f"bend {bend}", bend) for bend in bends]
    ok(client.post(f"/api/skills/{skill['id']}/demonstrations", json={"demonstrations": demos}), 201)
    return ok(client.post(f"/api/skills/{skill['id']}/fit"))


def stored(client: TestClient, skill_id: int) -> tuple[Any, ...]:
    """Everything the store holds about a skill (to compare before and after a rejected request)."""
    return (
        ok(client.get("/api/skills")),
        ok(client.get(f"/api/skills/{skill_id}")),
        ok(client.get(f"/api/skills/{skill_id}/demonstrations")),
        ok(client.get(f"/api/skills/{skill_id}/via-points")),
    )


def wait_for(
    condition: Callable[[], Any], timeout: float = 20.0, what: str = "condition", every: float = 0.01
) -> Any:
    """Poll ``condition()`` every ``every`` s until it returns something truthy (fails after ``timeout`` s)."""
    deadline = time.monotonic() + timeout
    while True:
        value = condition()
        if value:
            return value
        if time.monotonic() > deadline:
            pytest.fail(f"timed out after {timeout} s waiting for {what}")
        time.sleep(every)


def wait_job(client: TestClient, job_id: int, timeout: float = 60.0) -> dict[str, Any]:
    """The job once it has ended (polled every 0.1 s: each poll takes the GIL from the job)."""

    def ended() -> dict[str, Any] | None:
        job = ok(client.get(f"/api/jobs/{job_id}"))
        assert 0.0 <= job["progress"] <= 1.0
        return job if job["status"] not in ("queued", "running") else None

    return wait_for(ended, timeout, f"job {job_id}", every=0.1)
