"""Experiments as background jobs: list, start (202), poll the job until it ends."""

from __future__ import annotations

from pathlib import Path

from fastapi.testclient import TestClient

from app.experiments.report import EXPERIMENTS
from tests.app.api.conftest import fitted_position_skill, ok, wait_for, wait_job


def test_list_and_reject(client: TestClient) -> None:
    names = ok(client.get("/api/experiments"))
    assert names == list(EXPERIMENTS) and {"failure-ablation", "compliant-wiping"} <= set(names)
    (error,) = ok(client.post("/api/experiments/juggling"), 422)["detail"]
    assert error["loc"] == ["path", "name"] and "compliant-wiping" in error["msg"]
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


def mdn_training(client: TestClient, name: str) -> tuple[int, dict]:
    """A long MDN training (20000 steps, reporting every 10) on a fitted 2-D skill: (generalizer id, job)."""
    skill = fitted_position_skill(client, name=f"skill {name}", bends=(0.0, 1.0))
    demos = ok(client.get(f"/api/skills/{skill['id']}/demonstrations"))
    body = {
        "name": name,
        "skill_id": skill["id"],
        "kind": "mdn",
        "parameter_names": ["bend"],
        "config": {"n_steps": 20_000, "n_components": 1},
    }
    generalizer = ok(client.post("/api/generalizers", json=body), 201)
    train = {"queries": [[0.0], [1.0]], "demonstration_ids": [d["id"] for d in demos]}
    return generalizer["id"], ok(client.post(f"/api/generalizers/{generalizer['id']}/train", json=train), 202)


def test_jobs_report_progress_and_cancel_queued_at_once_running_at_their_next_report(
    client: TestClient,
) -> None:
    openapi = ok(client.get("/openapi.json"))
    parameters = openapi["paths"]["/api/experiments/{name}"]["post"]["parameters"]
    (name,) = [p for p in parameters if p["name"] == "name"]
    assert name["schema"]["enum"] == list(EXPERIMENTS)  # the one registry: all 8 are startable
    trainings = [mdn_training(client, f"long {k}") for k in range(2)]  # both workers busy
    queued = [ok(client.post(f"/api/experiments/{n}"), 202) for n in ("failure-ablation", "compliant-wiping")]
    assert [job["status"] for job in queued] == ["queued", "queued"]
    for job in queued:
        cancelled = ok(client.post(f"/api/jobs/{job['id']}/cancel"))
        assert cancelled["status"] == "cancelled" and cancelled["finished"] is not None
        assert "ended already" in ok(client.post(f"/api/jobs/{job['id']}/cancel"), 409)["detail"]
    generalizer_id, job = trainings[0]
    wait_for(lambda: ok(client.get(f"/api/jobs/{job['id']}"))["progress"] > 0, what="training progress")
    assert ok(client.get(f"/api/generalizers/{generalizer_id}"))["status"] == "training"
    for generalizer_id, job in trainings:
        ok(client.post(f"/api/jobs/{job['id']}/cancel"))
        ended = wait_job(client, job["id"])
        assert ended["status"] == "cancelled" and ended["progress"] < 1.0
        generalizer = ok(client.get(f"/api/generalizers/{generalizer_id}"))
        assert generalizer["status"] == "untrained" and generalizer["error"] == "training cancelled"
    ok(
        client.post(
            f"/api/generalizers/{generalizer_id}/train", json={"queries": [[0.0]], "weights": [[0.0] * 10]}
        ),
        422,
    )
    assert client.post("/api/jobs/999/cancel").status_code == 404
