"""A generalizer left "training" by a server that stopped mid-training is usable after a restart."""

from __future__ import annotations

from pathlib import Path

import pytest
from fastapi.testclient import TestClient
from sqlalchemy import create_engine, text

from app.main import create_app
from app.settings import Settings
from app.store import INTERRUPTED, parse_location
from tests.app.api.conftest import BASE, fitted_position_skill, ok, wait_job

pytestmark = pytest.mark.filterwarnings("ignore::sklearn.exceptions.ConvergenceWarning")


def test_a_generalizer_stuck_in_training_can_be_trained_and_deleted_after_restart(
    database: str | Path,
) -> None:
    settings = Settings(**{**BASE, "db": database, "simulate": False})
    with TestClient(create_app(settings)) as client:
        skill = fitted_position_skill(client, bends=(0.0, 1.0))
        body = {"name": "g", "skill_id": skill["id"], "kind": "kernel_regression", "parameter_names": ["b"]}
        generalizer = ok(client.post("/api/generalizers", json=body), 201)
    engine = create_engine(parse_location(database).url)
    with engine.begin() as connection:  # what a SIGTERM during the first training leaves
        connection.execute(text("UPDATE generalizers SET status = 'training', progress = 0.3"))
    engine.dispose()

    with TestClient(create_app(settings)) as client:
        url = f"/api/generalizers/{generalizer['id']}"
        recovered = ok(client.get(url))
        assert (recovered["status"], recovered["error"]) == ("failed", INTERRUPTED)
        train = {"queries": [[0.0], [1.0]], "weights": [[0.0] * 10, [1.0] * 10]}
        assert wait_job(client, ok(client.post(f"{url}/train", json=train), 202)["id"])["status"] == "done"
        assert ok(client.get(url))["status"] == "trained"
        assert client.delete(url).status_code == 204
