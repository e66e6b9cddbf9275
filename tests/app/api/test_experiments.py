"""Experiments as background jobs: list, start (202), poll the job until it ends."""

from __future__ import annotations

from pathlib import Path

from fastapi.testclient import TestClient

from tests.app.api.conftest import ok, wait_job


def test_list_and_reject(client: TestClient) -> None:
    names = ok(client.get("/api/experiments"))
    assert "one-obstacle" in names and "loo-em" in names and len(names) == 6
    assert "unknown experiment" in ok(client.post("/api/experiments/juggling"), 404)["detail"]
    for body in ({"seed": -1}, {"quick": "maybe"}, {"repeats": 3}):
        assert client.post("/api/experiments/one-obstacle", json=body).status_code == 422, body
    assert ok(client.get("/api/jobs")) == []


def test_run_a_quick_experiment(client: TestClient) -> None:
    job = ok(client.post("/api/experiments/one-obstacle", json={"seed": 0, "quick": True}), 202)
    assert job["kind"] == "experiment" and job["name"] == "one-obstacle"
    assert ok(client.get("/api/jobs"))[0]["id"] == job["id"]
    done = wait_job(client, job["id"], timeout=120.0)
    assert done["status"] == "done", done["error"]
    assert done["progress"] == 1.0 and done["finished"] >= done["started"]
    result = done["result"]
    assert result["name"] == "one-obstacle" and result["quick"] is True and result["rows"]
    assert (Path(result["out"]) / "results.json").is_file()
