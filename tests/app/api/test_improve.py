"""POST /api/generalizers/{id}/improve: reinforcement learning of the skill's weights in the task, as a job.

The seeded hit-ball skill with a kernel-regression generalizer trained over REST; the runs are tiny
(a few updates of 2 or 3 real MuJoCo rollouts).
"""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest
from fastapi.testclient import TestClient

from app.seed import EXAMPLES, HIT_BALL
from tests.app.api.conftest import MakeClient, ok, wait_job

TARGET = [1.15, -0.25]


@pytest.fixture
def hit_ball(make_client: MakeClient) -> tuple[TestClient, dict[str, Any], int]:
    """The app with the seeded hit-ball skill, and a kernel-regression generalizer of it trained over REST."""
    client = make_client(simulate=False, seed_examples=True, train_examples=False)
    skill = next(s for s in ok(client.get("/api/skills")) if s["name"] == HIT_BALL)
    demos = sorted(ok(client.get(f"/api/skills/{skill['id']}/demonstrations")), key=lambda d: d["id"])
    body = {
        "name": "stops",
        "skill_id": skill["id"],
        "kind": "kernel_regression",
        "parameter_names": ["stop_x", "stop_y"],
        "task": "hit_ball",
        "weight_scale": 100.0,
    }
    generalizer = ok(client.post("/api/generalizers", json=body), 201)
    with np.load(EXAMPLES, allow_pickle=False) as data:
        train = {"queries": data["hit_ball_stops"].tolist(), "demonstration_ids": [d["id"] for d in demos]}
    job = ok(client.post(f"/api/generalizers/{generalizer['id']}/train", json=train), 202)
    assert wait_job(client, job["id"])["status"] == "done"
    return client, skill, generalizer["id"]


def _weights(client: TestClient, skill_id: int) -> np.ndarray:
    return client.app.state.studio.skills.position_vmp(skill_id).weight_mean  # type: ignore[attr-defined]


def test_improve_stores_the_best_as_an_undoable_revision_and_stop_keeps_the_best(
    hit_ball: tuple[TestClient, dict[str, Any], int],
) -> None:
    client, skill, gid = hit_ball
    url, skill_url = f"/api/generalizers/{gid}/improve", f"/api/skills/{skill['id']}"
    before = _weights(client, skill["id"])
    body = {"query": TARGET, "method": "pibb", "n_updates": 2, "batch_size": 3, "seed": 2}
    job = ok(client.post(url, json=body), 202)
    assert job["kind"] == "improve" and job["name"] == f"generalizer {gid}"
    result = wait_job(client, job["id"])["result"]
    assert [p["rollouts"] for p in result["curve"]] == [0, 3, 6]
    start, first, second = result["curve"]
    assert second["best_cost"] <= first["best_cost"] <= min(first["mean_cost"], start["best_cost"])
    assert result["best_cost"] == result["curve"][-1]["best_cost"] and not result["stopped"]
    assert result["revision"] == ok(client.get(skill_url))["revision"] == skill["revision"] + 1
    np.testing.assert_array_equal(_weights(client, skill["id"]), result["best_weights"])
    ok(client.post(f"{skill_url}/via-points/undo"))
    np.testing.assert_array_equal(_weights(client, skill["id"]), before)

    response = client.post(f"{url}/stop")
    assert response.status_code == 409 and "is not improving its skill" in response.json()["detail"]
    long = ok(client.post(url, json={"query": TARGET, "n_updates": 200, "batch_size": 2}), 202)
    assert ok(client.post(f"{url}/stop"))["id"] == long["id"]
    stopped = wait_job(client, long["id"])
    assert stopped["status"] == "done" and stopped["result"]["stopped"]
    assert (
        stopped["result"]["rollouts"] < 400
        and len(stopped["result"]["curve"]) == 1 + stopped["result"]["rollouts"] // 2
    )
    np.testing.assert_array_equal(_weights(client, skill["id"]), stopped["result"]["best_weights"])


def test_bad_improve_requests_are_422_or_409_and_change_nothing(
    hit_ball: tuple[TestClient, dict[str, Any], int],
) -> None:
    client, skill, gid = hit_ball
    url = f"/api/generalizers/{gid}/improve"
    for change, field in (
        ({"n_updates": 0}, "n_updates"),
        ({"n_updates": 201}, "n_updates"),
        ({"batch_size": 1}, "batch_size"),
        ({"batch_size": 33}, "batch_size"),
        ({"method": "adam"}, "method"),
        ({"start": "demo"}, "start"),
        ({"mode": -1}, "mode"),
        ({"seed": -1}, "seed"),
        ({"query": []}, "query"),
    ):
        response = client.post(url, json={"query": TARGET, **change})
        assert response.status_code == 422 and field in response.text, (change, response.text)
    response = client.post(url, json={"query": TARGET, "mode": 3})
    assert response.status_code == 422
    assert response.json()["detail"] == (
        "mode must be an integer in [0, 0] (the generalizer has 1 modes here), got 3"
    )
    response = client.post(url, json={"query": [1.0]})
    assert response.status_code == 422 and "query must have 2 numbers" in response.json()["detail"]
    seeded = next(g for g in ok(client.get("/api/generalizers")) if g["id"] != gid)  # untrained
    response = client.post(f"/api/generalizers/{seeded['id']}/improve", json={"query": TARGET})
    assert response.status_code == 409 and "is not trained yet" in response.json()["detail"]
    assert client.post("/api/generalizers/999/improve", json={"query": TARGET}).status_code == 404

    running = ok(client.post(url, json={"query": TARGET, "n_updates": 200, "batch_size": 2}), 202)
    response = client.post(url, json={"query": TARGET})
    assert response.status_code == 409 and "is improving its skill already" in response.json()["detail"]
    assert ok(client.post(f"/api/jobs/{running['id']}/cancel"))["id"] == running["id"]
    assert wait_job(client, running["id"])["status"] == "cancelled"  # a cancel stores nothing
    assert ok(client.get(f"/api/skills/{skill['id']}"))["revision"] == skill["revision"]
