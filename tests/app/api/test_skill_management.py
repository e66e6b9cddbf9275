"""REST twins of the studio's skill management: duplicate, exclude a demonstration, undo a fit,
and the trajectory export (CSV, NPZ, JSON) with its 422s."""

from __future__ import annotations

import csv
import io
import json

import numpy as np
import pytest
from fastapi.testclient import TestClient

from app.io.trajectories import TRAJECTORY_FORMATS
from tests.app.api.conftest import create_skill, fitted_position_skill, ok, position_demo, stored


def test_duplicate_then_rename_and_delete_the_original(client: TestClient) -> None:
    skill = fitted_position_skill(client, bends=(1.0, 0.5))
    ok(client.post(f"/api/skills/{skill['id']}/via-points", json={"phase": 0.5, "position": [0.5, 1.2]}), 201)
    copy = ok(client.post(f"/api/skills/{skill['id']}/duplicate", json={"name": "path 2"}), 201)
    assert (copy["name"], copy["fitted"], copy["n_demonstrations"], copy["n_via_points"]) == (
        "path 2",
        True,
        2,
        1,
    )
    generate = {"n_steps": 11}
    assert (
        ok(client.post(f"/api/skills/{copy['id']}/generate", json=generate))["mean"]
        == ok(client.post(f"/api/skills/{skill['id']}/generate", json=generate))["mean"]
    )
    refused = client.post(f"/api/skills/{skill['id']}/duplicate", json={"name": "path 2"})
    assert refused.status_code == 409 and "a skill named 'path 2' exists already" in refused.json()["detail"]
    ok(client.delete(f"/api/skills/{skill['id']}"), 204)
    assert [s["name"] for s in ok(client.get("/api/skills"))] == ["path 2"]


def test_exclude_a_demonstration_refit_and_undo_the_fit(client: TestClient) -> None:
    skill = fitted_position_skill(client, bends=(1.0, 0.2))
    sid = skill["id"]
    before = ok(client.post(f"/api/skills/{sid}/generate", json={"n_steps": 11}))["mean"]
    demos = ok(client.get(f"/api/skills/{sid}/demonstrations"))
    assert [d["excluded"] for d in demos] == [False, False]
    changed = ok(client.patch(f"/api/skills/{sid}/demonstrations/{demos[1]['id']}", json={"excluded": True}))
    assert changed["excluded"] and changed["id"] == demos[1]["id"]
    refit = ok(client.post(f"/api/skills/{sid}/fit"))
    assert refit["revision"] == skill["revision"] + 1
    after = ok(client.post(f"/api/skills/{sid}/generate", json={"n_steps": 11}))["mean"]
    single = fitted_position_skill(client, "single", bends=(1.0,))
    assert after == ok(client.post(f"/api/skills/{single['id']}/generate", json={"n_steps": 11}))["mean"]

    ok(client.post(f"/api/skills/{sid}/via-points/undo"))
    assert ok(client.post(f"/api/skills/{sid}/generate", json={"n_steps": 11}))["mean"] == before
    assert ok(client.get(f"/api/skills/{sid}"))["revision"] == skill["revision"]


def test_a_bad_exclusion_is_a_422_that_changes_nothing(client: TestClient) -> None:
    skill = create_skill(client)
    added = ok(
        client.post(f"/api/skills/{skill['id']}/demonstrations", json={"demonstrations": [position_demo()]}),
        201,
    )
    before = stored(client, skill["id"])
    response = client.patch(
        f"/api/skills/{skill['id']}/demonstrations/{added[0]['id']}", json={"excluded": "maybe"}
    )
    assert response.status_code == 422 and response.json()["detail"][0]["loc"] == ["body", "excluded"]
    assert stored(client, skill["id"]) == before


def exported(client: TestClient, skill_id: int, fmt: str, steps: int) -> dict[str, np.ndarray]:
    """The arrays of an exported trajectory file, read back from its format."""
    response = client.get(f"/api/skills/{skill_id}/trajectory", params={"format": fmt, "steps": steps})
    assert response.status_code == 200, response.text
    assert response.headers["content-disposition"] == f'attachment; filename="path.{fmt}"'
    if fmt == "npz":
        with np.load(io.BytesIO(response.content), allow_pickle=False) as data:
            return {name: data[name] for name in data.files}
    if fmt == "json":
        body = json.loads(response.content)
        assert body["columns"] == {"mean": ["y0", "y1"], "velocity": ["vy0", "vy1"], "std": ["sy0", "sy1"]}
        return {k: np.asarray(body[k]) for k in ("phase", "time", "mean", "velocity", "std")}
    rows = list(csv.reader(io.StringIO(response.text)))
    assert rows[0] == ["phase", "time", "y0", "y1", "vy0", "vy1", "sy0", "sy1"]
    table = np.array(rows[1:], dtype=float)
    return {
        "phase": table[:, 0],
        "time": table[:, 1],
        "mean": table[:, 2:4],
        "velocity": table[:, 4:6],
        "std": table[:, 6:8],
    }


@pytest.mark.parametrize("fmt", TRAJECTORY_FORMATS)
def test_an_exported_trajectory_holds_the_services_mean_and_velocity(client: TestClient, fmt: str) -> None:
    skill = fitted_position_skill(client, bends=(1.0, 0.5))
    ok(client.post(f"/api/skills/{skill['id']}/via-points", json={"phase": 0.3, "position": [0.6, 0.4]}), 201)
    arrays = exported(client, skill["id"], fmt, 41)
    service = client.app.state.studio.skills.generate(skill["id"], 41, velocity="time")
    for name in ("phase", "time", "mean", "velocity", "std"):
        np.testing.assert_array_equal(arrays[name], getattr(service, name), err_msg=name)
    assert np.allclose(arrays["mean"][np.argmin(np.abs(arrays["phase"] - 0.3))], [0.6, 0.4], atol=1e-9)


@pytest.mark.parametrize(
    ("params", "where"),
    [
        ({"format": "xlsx"}, "format"),
        ({"steps": 1}, "steps"),
        ({"steps": 10_001}, "steps"),
        ({"steps": "ten"}, "steps"),
    ],
)
def test_a_bad_export_request_is_a_422_naming_the_parameter(
    client: TestClient, params: dict, where: str
) -> None:
    skill = fitted_position_skill(client)
    response = client.get(f"/api/skills/{skill['id']}/trajectory", params=params)
    assert response.status_code == 422
    assert response.json()["detail"][0]["loc"] == ["query", where]


def test_exporting_an_unfitted_skill_is_a_conflict(client: TestClient) -> None:
    skill = create_skill(client)
    response = client.get(f"/api/skills/{skill['id']}/trajectory")
    assert response.status_code == 409 and "not fitted yet" in response.json()["detail"]
