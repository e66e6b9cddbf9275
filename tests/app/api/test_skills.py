"""Skills through the API: create, list, get, rename, delete, fit, executions and generate."""

from __future__ import annotations

import numpy as np
import pytest
from fastapi.testclient import TestClient

from app.limits import MAX_OUTPUT_NUMBERS
from tests.app.api.conftest import create_skill, fitted_position_skill, ok, position_demo, stored


def test_create_list_get_update_delete(client: TestClient) -> None:
    assert ok(client.get("/api/skills")) == []
    skill = create_skill(client, "reach")
    assert skill["name"] == "reach" and skill["kind"] == "position" and not skill["fitted"]
    assert skill["config"] == {
        "kind": "position",
        "n_dims": 2,
        "n_kernels": 5,
        "elementary": "linear",
        "duration": 2.0,
        "regularization": 1e-6,
    }
    assert ok(client.get("/api/skills")) == [skill]
    assert ok(client.get(f"/api/skills/{skill['id']}")) == skill

    renamed = ok(client.patch(f"/api/skills/{skill['id']}", json={"name": "reach far", "scene": "reach"}))
    assert renamed["name"] == "reach far" and renamed["scene"] == "reach"

    assert client.delete(f"/api/skills/{skill['id']}").status_code == 204
    assert ok(client.get("/api/skills")) == []
    assert ok(client.get(f"/api/skills/{skill['id']}"), 404)["detail"] == f"no skill with id {skill['id']}"


def test_config_defaults_apply_for_a_taskspace_skill(client: TestClient) -> None:
    skill = ok(client.post("/api/skills", json={"name": "pose", "config": {"kind": "taskspace"}}), 201)
    assert skill["kind"] == "taskspace" and skill["arm"] == "right"
    assert skill["config"]["n_dims"] == 3 and skill["config"]["n_kernels"] == 20


@pytest.mark.parametrize(
    ("body", "status"),
    [
        ({"name": "x", "config": {"kind": "joint"}}, 422),  # unknown kind
        ({"name": "x", "config": {"n_dims": 2}}, 422),  # kind missing
        ({"name": "", "config": {"kind": "position"}}, 422),
        ({"name": "x", "config": {"kind": "position", "n_kernels": 1}}, 422),
        ({"name": "x", "config": {"kind": "position", "duration": -1}}, 422),
        ({"name": "x", "config": {"kind": "position", "colour": "red"}}, 422),  # unknown key
        ({"name": "x", "config": {"kind": "taskspace", "n_dims": 2}}, 422),  # the service's check
        ({"name": "x", "config": {"kind": "position"}, "scene": "/etc/passwd"}, 422),  # names only
        ({"name": "x", "config": {"kind": "position"}, "arm": "../right"}, 422),
        ({"name": "taken", "config": {"kind": "position"}}, 409),
    ],
)
def test_bad_skills_are_rejected_and_change_nothing(client: TestClient, body: dict, status: int) -> None:
    skill = create_skill(client, "taken")
    before = stored(client, skill["id"])
    response = client.post("/api/skills", json=body)
    assert response.status_code == status, response.text
    assert isinstance(response.json()["detail"], (str, list))
    assert stored(client, skill["id"]) == before


def test_nan_in_a_config_is_422(client: TestClient) -> None:
    text = '{"name": "x", "config": {"kind": "position", "duration": NaN}}'
    response = client.post("/api/skills", content=text, headers={"content-type": "application/json"})
    assert response.status_code == 422
    assert response.json()["detail"][0]["loc"] == ["body", "config", "duration"]
    assert ok(client.get("/api/skills")) == []


def test_rename_to_a_taken_name_is_409(client: TestClient) -> None:
    create_skill(client, "a")
    b = create_skill(client, "b")
    before = stored(client, b["id"])
    assert client.patch(f"/api/skills/{b['id']}", json={"name": "a"}).status_code == 409
    assert client.patch(f"/api/skills/{b['id']}", json={"name": "  "}).status_code == 422
    assert stored(client, b["id"]) == before


@pytest.mark.parametrize(
    ("method", "path"),
    [
        ("get", "/api/skills/999"),
        ("patch", "/api/skills/999"),
        ("delete", "/api/skills/999"),
        ("post", "/api/skills/999/fit"),
        ("get", "/api/skills/999/executions"),
        ("post", "/api/skills/999/generate"),
    ],
)
def test_unknown_skill_is_404(client: TestClient, method: str, path: str) -> None:
    kwargs = {"json": {"name": "x"}} if method == "patch" else {}
    response = client.request(method.upper(), path, **kwargs)
    assert response.status_code == 404, response.text
    assert response.json() == {"detail": "no skill with id 999"}


def test_ids_out_of_range_are_422_not_500(client: TestClient) -> None:
    for path in ("/api/skills/0", "/api/skills/-1", f"/api/skills/{2**70}", "/api/skills/abc"):
        assert client.get(path).status_code == 422, path


def test_fit_needs_demonstrations(client: TestClient) -> None:
    skill = create_skill(client)
    before = stored(client, skill["id"])
    assert "no demonstrations" in ok(client.post(f"/api/skills/{skill['id']}/fit"), 409)["detail"]
    assert ok(client.post(f"/api/skills/{skill['id']}/generate"), 409)["detail"].endswith("fit it first")
    assert stored(client, skill["id"]) == before


def test_fit_and_generate(client: TestClient) -> None:
    skill = fitted_position_skill(client)
    assert skill["fitted"] and skill["duration"] == pytest.approx(1.0)
    demo = position_demo()
    out = ok(client.post(f"/api/skills/{skill['id']}/generate", json={"n_steps": 21}))
    assert set(out) == {"phase", "time", "mean", "std", "samples", "positions", "departure"}
    assert out["phase"][0] == 1.0 and out["phase"][-1] == 0.0 and len(out["phase"]) == 21
    np.testing.assert_allclose(out["time"], np.linspace(0.0, 1.0, 21), atol=1e-12)
    mean = np.array(out["mean"])
    assert mean.shape == (21, 2) and out["positions"] == out["mean"]
    np.testing.assert_allclose(mean[0], demo["values"][0], atol=1e-9)  # start and goal are met
    np.testing.assert_allclose(mean[-1], demo["values"][-1], atol=1e-9)
    assert out["samples"] == []

    sampled = ok(client.post(f"/api/skills/{skill['id']}/generate", json={"n_samples": 3, "seed": 7}))
    assert np.shape(sampled["samples"]) == (3, 100, 2)
    again = ok(client.post(f"/api/skills/{skill['id']}/generate", json={"n_samples": 3, "seed": 7}))
    assert again["samples"] == sampled["samples"]  # seeded


def test_velocity_in_phase_and_in_time(client: TestClient) -> None:
    skill = fitted_position_skill(client)
    url = f"/api/skills/{skill['id']}/generate"
    per_second = np.array(ok(client.post(url, json={"velocity": True, "domain": "time"}))["velocity"])
    per_phase = np.array(ok(client.post(url, json={"velocity": True}))["velocity"])
    # The phase x = 1 - t / T with T = 1 s: dy/dx = -T dy/dt.
    np.testing.assert_allclose(per_phase, -1.0 * per_second, atol=1e-12)
    assert per_second[:, 0] == pytest.approx(1.0, abs=1e-6)  # the x coordinate moves at 1 unit/s


@pytest.mark.parametrize(
    "body",
    [
        {"n_steps": 1},
        {"n_steps": 10_001},
        {"n_steps": 2.5},
        {"n_samples": -1},
        {"n_samples": 101},
        {"seed": -1},
        {"domain": "space"},
        {"speed": 2},
    ],
)
def test_bad_generate_requests_are_422(client: TestClient, body: dict) -> None:
    skill = fitted_position_skill(client)
    assert client.post(f"/api/skills/{skill['id']}/generate", json=body).status_code == 422


def test_executions_start_empty(client: TestClient) -> None:
    skill = create_skill(client)
    assert ok(client.get(f"/api/skills/{skill['id']}/executions")) == []


def test_a_generate_above_the_output_ceiling_is_422_naming_the_product(client: TestClient) -> None:
    skill = fitted_position_skill(client)
    url = f"/api/skills/{skill['id']}/generate"
    response = client.post(url, json={"n_steps": 10_000, "n_samples": 100, "seed": 1})
    assert response.status_code == 422, response.text
    detail = response.json()["detail"]
    assert "n_steps * (n_samples + 1) * dims = 10000 * 101 * 2 = 2020000 numbers" in detail
    assert f"at most {MAX_OUTPUT_NUMBERS}" in detail
    assert np.shape(ok(client.post(url, json={"n_steps": 10_000, "n_samples": 3}))["samples"]) == (
        3,
        10_000,
        2,
    )
    schema = ok(client.get("/openapi.json"))["components"]["schemas"]["GenerateIn"]
    assert str(MAX_OUTPUT_NUMBERS) in schema["description"]


def test_a_large_generate_streams_the_services_arrays(client: TestClient) -> None:
    """10,000 steps and 20 samples of a 2-D skill (420,000 numbers) go out as a streamed body."""
    skill = fitted_position_skill(client)
    response = client.post(
        f"/api/skills/{skill['id']}/generate", json={"n_steps": 10_000, "n_samples": 20, "seed": 3}
    )
    assert response.status_code == 200, response.text
    assert "content-length" not in response.headers  # streamed: encoded while it is sent
    out = response.json()
    service = client.app.state.studio.skills.generate(skill["id"], 10_000, 20, 3)  # type: ignore[attr-defined]
    for name in ("phase", "time", "mean", "std", "samples"):
        np.testing.assert_array_equal(np.array(out[name]), getattr(service, name), err_msg=name)
    assert out["positions"] == out["mean"]
    small = client.post(f"/api/skills/{skill['id']}/generate", json={"n_steps": 21})
    assert int(small.headers["content-length"]) == len(small.content)  # small bodies go in one piece
