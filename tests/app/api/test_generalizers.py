"""Generalizers: create, train from demonstrations as a job, query, replay, delete."""

from __future__ import annotations

import numpy as np
import pytest
from fastapi.testclient import TestClient

from tests.app.api.conftest import fitted_position_skill, ok, wait_job

# Four noise-free pairs: the GP's hyperparameters end on their bounds, which sklearn reports.
pytestmark = pytest.mark.filterwarnings("ignore::sklearn.exceptions.ConvergenceWarning")

BENDS = (0.0, 0.5, 1.0, 1.5)


def trained(client: TestClient) -> tuple[dict, dict]:
    """A fitted 2-D skill with one demonstration per bend, and a GP trained on (bend, weights)."""
    skill = fitted_position_skill(client, bends=BENDS)
    demos = ok(client.get(f"/api/skills/{skill['id']}/demonstrations"))
    body = {
        "name": "bend",
        "skill_id": skill["id"],
        "kind": "gpr",
        "parameter_names": ["bend"],
        "config": {"kernel": "dot"},  # the weights are linear in the bend
    }
    generalizer = ok(client.post("/api/generalizers", json=body), 201)
    assert generalizer["status"] == "untrained" and not generalizer["trained"]
    assert generalizer["config"] == {"model": {"kernel": "dot"}, "task": None, "weight_scale": 1.0}
    train = {"queries": [[b] for b in BENDS], "demonstration_ids": [d["id"] for d in demos]}
    job = ok(client.post(f"/api/generalizers/{generalizer['id']}/train", json=train), 202)
    assert job["kind"] == "train" and job["status"] in ("running", "done")
    done = wait_job(client, job["id"])
    assert done["status"] == "done", done
    assert done["progress"] == 1.0 and done["result"] == {"n_pairs": 4}
    return skill, ok(client.get(f"/api/generalizers/{generalizer['id']}"))


def test_train_query_and_delete(client: TestClient) -> None:
    skill, generalizer = trained(client)
    assert generalizer["status"] == "trained" and generalizer["trained"] and generalizer["progress"] == 1.0
    assert ok(client.get("/api/generalizers")) == [generalizer]
    assert [job["kind"] for job in ok(client.get("/api/jobs"))] == ["train"]

    url = f"/api/generalizers/{generalizer['id']}/query"
    out = ok(client.post(url, json={"query": [1.0], "n_steps": 11, "n_samples": 2, "seed": 3}))
    assert sum(mode["weight"] for mode in out["modes"]) == pytest.approx(1.0)
    assert out["most_probable"] == 0 and out["query"] == [1.0] and len(out["phase"]) == 11
    path = np.array(out["modes"][0]["path"])
    assert path.shape == (11, 2) and len(out["modes"][0]["weights"]) == 10
    # the bend-1 demonstration: y = sin(pi t), so mid-way y is about 1
    assert path[5, 1] == pytest.approx(1.0, abs=0.05)
    assert np.shape(out["samples"]) == (2, 11, 2)

    assert client.delete(f"/api/generalizers/{generalizer['id']}").status_code == 204
    assert ok(client.get("/api/generalizers")) == []
    assert client.get(f"/api/generalizers/{generalizer['id']}").status_code == 404
    assert ok(client.get(f"/api/skills/{skill['id']}"))["fitted"]


def test_replay_without_a_task_is_409(client: TestClient) -> None:
    _, generalizer = trained(client)
    response = client.post(f"/api/generalizers/{generalizer['id']}/replay", json={"query": [1.0]})
    assert response.status_code == 409
    assert "no task" in response.json()["detail"]


def test_ranking_needs_a_task_and_a_ranker_and_bounded_sizes(client: TestClient) -> None:
    _, generalizer = trained(client)
    url = f"/api/generalizers/{generalizer['id']}"
    for body, field in (
        ({"n_tasks": 201}, "n_tasks"),
        ({"n_samples": -1}, "n_samples"),
        ({"seed": -1}, "seed"),
    ):
        response = client.post(f"{url}/ranker", json=body)
        assert response.status_code == 422 and field in response.text, body
    response = client.post(f"{url}/ranker", json={})
    assert response.status_code == 409 and "has no task whose check could label" in response.json()["detail"]
    response = client.post(f"{url}/query", json={"query": [1.0], "rank": True})
    assert (
        response.status_code == 409 and "has not learned to rank its samples yet" in response.json()["detail"]
    )
    response = client.post(f"{url}/replay", json={"query": [1.0], "rank": True})
    assert response.status_code == 409  # no task: nothing to replay, ranked or not
    assert ok(client.get(url)) == generalizer  # nothing changed


def test_bad_queries_are_422(client: TestClient) -> None:
    _, generalizer = trained(client)
    url = f"/api/generalizers/{generalizer['id']}/query"
    for text in (
        '{"query": [1.0, 2.0]}',  # two numbers for one parameter
        '{"query": []}',
        '{"query": [NaN]}',
        '{"query": [1.0], "n_steps": 1}',
        '{"query": [1.0], "n_samples": 1000}',
        '{"query": 1.0}',
    ):
        response = client.post(url, content=text, headers={"content-type": "application/json"})
        assert response.status_code == 422, (text, response.text)
    assert ok(client.get(f"/api/generalizers/{generalizer['id']}")) == generalizer


def test_bad_generalizers_and_training_are_rejected(client: TestClient) -> None:
    skill = fitted_position_skill(client, bends=BENDS)
    demos = [d["id"] for d in ok(client.get(f"/api/skills/{skill['id']}/demonstrations"))]
    base = {"name": "g", "skill_id": skill["id"], "kind": "gpr", "parameter_names": ["bend"]}
    for change, status in (
        ({"kind": "oracle"}, 422),
        ({"name": "   "}, 422),
        ({"parameter_names": []}, 422),
        ({"parameter_names": ["a", "a"]}, 422),
        ({"config": {"colour": 1}}, 422),
        ({"task": "juggling"}, 422),
        ({"weight_scale": 0}, 422),
        ({"skill_id": 999}, 404),
    ):
        assert client.post("/api/generalizers", json={**base, **change}).status_code == status, change
    assert ok(client.get("/api/generalizers")) == []

    generalizer = ok(client.post("/api/generalizers", json=base), 201)
    assert client.post("/api/generalizers", json=base).status_code == 409  # the name is taken
    url = f"/api/generalizers/{generalizer['id']}/train"
    queries = [[b] for b in BENDS]
    for body, status in (
        ({"queries": [[0.0, 1.0]] * 4, "demonstration_ids": demos}, 422),  # 2 columns, 1 parameter
        ({"queries": queries[:3], "demonstration_ids": demos}, 422),  # 3 queries, 4 demos
        ({"queries": queries}, 422),  # neither weights nor demonstrations
        ({"queries": queries, "weights": [[0.0] * 9] * 4}, 422),  # 9 weights, the skill has 10
        ({"queries": [[1.0], [2.0, 3.0]], "weights": [[0.0] * 10] * 2}, 422),  # ragged
        ({"queries": queries, "demonstration_ids": [*demos[:3], 999]}, 404),
    ):
        response = client.post(url, json=body)
        assert response.status_code == status, (body, response.text)
    assert ok(client.get(f"/api/generalizers/{generalizer['id']}")) == generalizer
    assert ok(client.get("/api/jobs")) == []
    # an untrained generalizer cannot answer
    assert (
        client.post(f"/api/generalizers/{generalizer['id']}/query", json={"query": [1.0]}).status_code == 409
    )


def test_train_from_weights(client: TestClient) -> None:
    skill = fitted_position_skill(client, bends=BENDS)
    body = {"name": "w", "skill_id": skill["id"], "kind": "kernel_regression", "parameter_names": ["b"]}
    generalizer = ok(client.post("/api/generalizers", json=body), 201)
    weights = [[b * k for k in range(10)] for b in BENDS]
    train = {"queries": [[b] for b in BENDS], "weights": weights}
    job = ok(client.post(f"/api/generalizers/{generalizer['id']}/train", json=train), 202)
    assert wait_job(client, job["id"])["status"] == "done"
    out = ok(client.post(f"/api/generalizers/{generalizer['id']}/query", json={"query": [0.5]}))
    assert sum(mode["weight"] for mode in out["modes"]) == pytest.approx(1.0)


@pytest.mark.parametrize(
    ("method", "path"),
    [
        ("get", "/api/generalizers/999"),
        ("delete", "/api/generalizers/999"),
        ("post", "/api/generalizers/999/train"),
        ("post", "/api/generalizers/999/query"),
        ("post", "/api/generalizers/999/replay"),
        ("post", "/api/generalizers/999/ranker"),
        ("get", "/api/jobs/999"),
    ],
)
def test_unknown_ids_are_404(client: TestClient, method: str, path: str) -> None:
    bodies = {"train": {"queries": [[0.0], [1.0]], "weights": [[0.0], [1.0]]}, "ranker": {}}
    body = bodies.get(path.rsplit("/", 1)[1], {"query": [1.0]})
    response = client.request(method.upper(), path, json=body if method == "post" else None)
    assert response.status_code == 404, response.text


@pytest.mark.parametrize(
    ("kind", "config", "message"),
    [
        (
            "mdn",
            {"n_steps": 10**12},
            "config.n_steps of a 'mdn' generalizer must lie in [1, 20000], got 1000000000000",
        ),
        (
            "mdn",
            {"trunk": {"type": "dense", "hidden": 10**6}},
            "config.trunk.hidden of a 'mdn' generalizer must lie in [1, 512]",
        ),
        ("moe", {"n_experts": 500}, "config.n_experts of a 'moe' generalizer must lie in [1, 20], got 500"),
        ("gpr", {"n_restarts": 10**9}, "config.n_restarts of a 'gpr' generalizer must lie in [0, 20]"),
        ("lwr", {"n_centres": 10**7}, "config.n_centres of a 'lwr' generalizer must lie in [1, 1000]"),
        ("svr", {"C": 1e300}, "config.C of a 'svr' generalizer must lie in [0, 1e+06]"),
        (
            "kernel_regression",
            {"colour": 3},
            "config.colour of a 'kernel_regression' generalizer is not a known",
        ),
    ],
    ids=["mdn steps", "mdn hidden", "moe experts", "gpr restarts", "lwr centres", "svr C", "unknown"],
)
def test_generalizer_configs_are_bounded(client: TestClient, kind: str, config: dict, message: str) -> None:
    skill = fitted_position_skill(client)
    body = {"name": "g", "skill_id": skill["id"], "kind": kind, "parameter_names": ["q"], "config": config}
    response = client.post("/api/generalizers", json=body)
    assert response.status_code == 422 and message in response.json()["detail"], response.text
    assert ok(client.get("/api/generalizers")) == []


def test_a_generalized_mode_downloads_as_the_skill_run_with_its_weights(client: TestClient) -> None:
    skill, generalizer = trained(client)
    gid = generalizer["id"]
    url = f"/api/generalizers/{gid}/export"
    response = client.post(url, json={"query": [1.0], "format": "json", "rate": 50})
    assert response.status_code == 200, response.text
    assert response.headers["content-disposition"].startswith(
        'attachment; filename="path_mode_0_of_bend_at_1'
    )
    body = response.json()
    assert body["motion"] == "mode 0 of bend at 1" and body["kind"] == "position"
    duration = ok(client.get(f"/api/skills/{skill['id']}"))["duration"]
    assert body["time"][0] == 0.0 and body["time"][-1] == pytest.approx(duration)
    assert np.diff(body["time"])[:-1] == pytest.approx(1 / 50)
    # the mode's path at the export's phases: the query's own path, through the same weights
    out = ok(client.post(f"/api/generalizers/{gid}/query", json={"query": [1.0], "n_steps": 2}))
    np.testing.assert_allclose(body["mean"][0], out["modes"][0]["path"][0], atol=1e-12)
    np.testing.assert_allclose(body["mean"][-1], out["modes"][0]["path"][-1], atol=1e-12)
    # velocity by finite differences of the mode's own motion
    mean, time = np.array(body["mean"]), np.array(body["time"])
    np.testing.assert_allclose(body["velocity"][5], (mean[6] - mean[4]) / (time[6] - time[4]), rtol=1e-9)

    csv_file = client.post(url, json={"query": [0.5], "format": "csv"})
    assert csv_file.status_code == 200 and csv_file.text.startswith("phase,time,")
    assert (
        "mode must be an index in [0, 0]"
        in ok(client.post(url, json={"query": [1.0], "mode": 3}), 422)["detail"]
    )
    assert client.post(url, json={"query": [1.0], "format": "mcap"}).status_code == 422  # not a mode's format
    assert client.post(url, json={"query": [1.0], "rate": 0}).status_code == 422
    assert client.post("/api/generalizers/999/export", json={"query": [1.0]}).status_code == 404
