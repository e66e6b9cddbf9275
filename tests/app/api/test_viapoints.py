"""Via-points: the generated mean passes through them; update, delete, undo and redo round trips."""

from __future__ import annotations

import numpy as np
import pytest
from fastapi.testclient import TestClient

from tests.app.api.conftest import MakeClient, create_skill, fitted_position_skill, ok, stored

GRID = 101  # n_steps with phase 0.5 on the grid (index 50), and 0.25 (index 75)


def mean_at(client: TestClient, skill_id: int, phase: float) -> np.ndarray:
    out = ok(client.post(f"/api/skills/{skill_id}/generate", json={"n_steps": GRID}))
    index = round((1.0 - phase) * (GRID - 1))
    assert out["phase"][index] == phase
    return np.array(out["mean"][index])


def test_the_mean_passes_through_an_added_via_point(client: TestClient) -> None:
    skill = fitted_position_skill(client)
    url = f"/api/skills/{skill['id']}/via-points"
    assert ok(client.get(url)) == []
    point = ok(client.post(url, json={"phase": 0.5, "position": [0.3, 1.7]}), 201)
    assert point == {
        "id": point["id"],
        "phase": 0.5,
        "position": [0.3, 1.7],
        "orientation": None,
        "position_sigma": 0.0,
        "orientation_sigma": 0.0,
        "mode": "auto",
        "source": "api",
    }
    np.testing.assert_allclose(mean_at(client, skill["id"], 0.5), [0.3, 1.7], atol=1e-9)
    assert ok(client.get(url)) == [point]
    assert ok(client.get(f"/api/skills/{skill['id']}"))["n_via_points"] == 1


def test_update_delete_undo_redo_round_trip(client: TestClient) -> None:
    skill = fitted_position_skill(client)
    url = f"/api/skills/{skill['id']}/via-points"
    free = mean_at(client, skill["id"], 0.5)
    first = ok(client.post(url, json={"phase": 0.5, "position": [0.3, 1.7], "mode": "elementary"}), 201)

    moved = ok(client.patch(f"{url}/{first['id']}", json={"phase": 0.25, "position": [0.8, 0.2]}))
    assert moved["phase"] == 0.25 and moved["position"] == [0.8, 0.2] and moved["mode"] == "elementary"
    np.testing.assert_allclose(mean_at(client, skill["id"], 0.25), [0.8, 0.2], atol=1e-9)
    assert [p["phase"] for p in ok(client.get(url))] == [0.25]

    soft = ok(client.patch(f"{url}/{moved['id']}", json={"position_sigma": 0.5}))
    assert soft["position_sigma"] == 0.5

    assert client.delete(f"{url}/{soft['id']}").status_code == 204
    assert ok(client.get(url)) == []
    np.testing.assert_allclose(mean_at(client, skill["id"], 0.5), free, atol=1e-9)

    undone = ok(client.post(f"{url}/undo"))  # back before the delete
    assert [(p["phase"], p["position_sigma"]) for p in undone] == [(0.25, 0.5)]
    assert ok(client.get(url)) == undone
    undone = ok(client.post(f"{url}/undo"))  # before the tolerance
    assert [(p["phase"], p["position_sigma"]) for p in undone] == [(0.25, 0.0)]
    undone = ok(client.post(f"{url}/undo"))  # before the move
    assert [(p["phase"], p["position"]) for p in undone] == [(0.5, [0.3, 1.7])]
    np.testing.assert_allclose(mean_at(client, skill["id"], 0.5), [0.3, 1.7], atol=1e-9)
    assert ok(client.post(f"{url}/undo")) == []  # before the first via-point
    assert "nothing to undo" in ok(client.post(f"{url}/undo"), 409)["detail"]

    redone = ok(client.post(f"{url}/redo"))
    assert [(p["phase"], p["position"]) for p in redone] == [(0.5, [0.3, 1.7])]
    np.testing.assert_allclose(mean_at(client, skill["id"], 0.5), [0.3, 1.7], atol=1e-9)
    for _ in range(3):
        ok(client.post(f"{url}/redo"))
    assert ok(client.get(url)) == []
    assert "nothing to redo" in ok(client.post(f"{url}/redo"), 409)["detail"]


def test_adding_at_the_same_phase_replaces(client: TestClient) -> None:
    skill = fitted_position_skill(client)
    url = f"/api/skills/{skill['id']}/via-points"
    ok(client.post(url, json={"phase": 0.5, "position": [0.3, 1.7]}), 201)
    ok(client.post(url, json={"phase": 0.5, "position": [0.4, 1.2], "source": "drag"}), 201)
    (point,) = ok(client.get(url))
    assert point["position"] == [0.4, 1.2] and point["source"] == "drag"
    np.testing.assert_allclose(mean_at(client, skill["id"], 0.5), [0.4, 1.2], atol=1e-9)


BAD_POINTS = [
    ("phase above 1", '{"phase": 1.5, "position": [0, 0]}'),
    ("phase below 0", '{"phase": -0.1, "position": [0, 0]}'),
    ("NaN phase", '{"phase": NaN, "position": [0, 0]}'),
    ("NaN position", '{"phase": 0.5, "position": [NaN, 0]}'),
    ("Infinity sigma", '{"phase": 0.5, "position": [0, 0], "position_sigma": Infinity}'),
    ("negative sigma", '{"phase": 0.5, "position": [0, 0], "position_sigma": -1}'),
    ("position of 3", '{"phase": 0.5, "position": [0, 0, 0]}'),
    ("orientation on a position skill", '{"phase": 0.5, "orientation": [1, 0, 0, 0]}'),
    ("orientation of 3", '{"phase": 0.5, "position": [0, 0], "orientation": [1, 0, 0]}'),
    ("nothing to meet", '{"phase": 0.5}'),
    ("unknown mode", '{"phase": 0.5, "position": [0, 0], "mode": "magic"}'),
    ("unknown source", '{"phase": 0.5, "position": [0, 0], "source": "robot"}'),
    ("unknown field", '{"phase": 0.5, "position": [0, 0], "weight": 1}'),
    ("strings", '{"phase": "half", "position": [0, 0]}'),
]


@pytest.mark.parametrize(("case", "text"), BAD_POINTS, ids=[case for case, _ in BAD_POINTS])
def test_bad_via_points_are_422_and_change_nothing(client: TestClient, case: str, text: str) -> None:
    skill = fitted_position_skill(client)
    url = f"/api/skills/{skill['id']}/via-points"
    ok(client.post(url, json={"phase": 0.5, "position": [0.3, 1.7]}), 201)
    before = stored(client, skill["id"])
    response = client.post(url, content=text, headers={"content-type": "application/json"})
    assert response.status_code == 422, (case, response.text)
    assert stored(client, skill["id"]) == before


BAD_UPDATES = [
    ("phase above 1", '{"phase": 2}'),
    ("null phase", '{"phase": null}'),
    ("NaN position", '{"position": [0, NaN]}'),
    ("position of 1", '{"position": [0]}'),
    ("null position and no orientation", '{"position": null}'),
    ("empty", "{}"),
    ("source is not changed", '{"source": "drag"}'),
]


@pytest.mark.parametrize(("case", "text"), BAD_UPDATES, ids=[case for case, _ in BAD_UPDATES])
def test_bad_updates_are_422_and_change_nothing(client: TestClient, case: str, text: str) -> None:
    skill = fitted_position_skill(client)
    url = f"/api/skills/{skill['id']}/via-points"
    point = ok(client.post(url, json={"phase": 0.5, "position": [0.3, 1.7]}), 201)
    before = stored(client, skill["id"])
    response = client.patch(
        f"{url}/{point['id']}", content=text, headers={"content-type": "application/json"}
    )
    assert response.status_code == 422, (case, response.text)
    assert stored(client, skill["id"]) == before


def test_unknown_ids_are_404(client: TestClient) -> None:
    skill = fitted_position_skill(client)
    other = fitted_position_skill(client, "other")
    url = f"/api/skills/{skill['id']}/via-points"
    foreign = ok(
        client.post(f"/api/skills/{other['id']}/via-points", json={"phase": 0.5, "position": [0, 1]}), 201
    )
    before = stored(client, skill["id"])
    assert client.patch(f"{url}/999", json={"phase": 0.3}).status_code == 404
    assert client.patch(f"{url}/{foreign['id']}", json={"phase": 0.3}).status_code == 404
    assert client.delete(f"{url}/999").status_code == 404
    for path in ("", "/undo", "/redo"):
        response = client.request("GET" if not path else "POST", f"/api/skills/999/via-points{path}")
        assert response.status_code == 404, path
    assert (
        client.post("/api/skills/999/via-points", json={"phase": 0.5, "position": [0, 0]}).status_code == 404
    )
    assert stored(client, skill["id"]) == before


def test_via_points_of_an_unfitted_skill_are_stored_and_applied_at_fit(client: TestClient) -> None:
    skill = create_skill(client)
    url = f"/api/skills/{skill['id']}/via-points"
    ok(client.post(url, json={"phase": 0.5, "position": [0.3, 1.7]}), 201)
    assert client.post(f"/api/skills/{skill['id']}/generate").status_code == 409
    demo = {"name": "d", "times": [0.0, 0.5, 1.0], "values": [[0, 0], [0.5, 1], [1, 0]]}
    ok(client.post(f"/api/skills/{skill['id']}/demonstrations", json={"demonstrations": [demo]}), 201)
    ok(client.post(f"/api/skills/{skill['id']}/fit"))
    np.testing.assert_allclose(mean_at(client, skill["id"], 0.5), [0.3, 1.7], atol=1e-9)


@pytest.mark.parametrize(
    ("body", "message"),
    [
        ({"phase": 0.5, "position": [0.5, 0.5], "position_sigma": 1e308}, "less than or equal to 1000"),
        ({"phase": 0.5, "position": [1e308, 0.5]}, "less than or equal to 1000"),
        ({"phase": 0.5, "position": [0.5, -2000.0]}, "greater than or equal to -1000"),
        ({"phase": 1.5, "position": [0.5, 0.5]}, "less than or equal to 1"),
    ],
    ids=["sigma 1e308", "position 1e308", "position -2 km", "phase 1.5"],
)
def test_extreme_via_points_are_refused_at_the_door(client: TestClient, body: dict, message: str) -> None:
    skill = fitted_position_skill(client)
    before = stored(client, skill["id"])
    response = client.post(f"/api/skills/{skill['id']}/via-points", json=body)
    assert response.status_code == 422 and message in str(response.json()["detail"]), response.text
    assert stored(client, skill["id"]) == before
    generated = ok(client.post(f"/api/skills/{skill['id']}/generate", json={"n_steps": 5}))
    assert len(generated["mean"]) == 5  # the skill still works


def test_a_skill_says_whether_undo_and_redo_have_a_step(client: TestClient) -> None:
    skill = fitted_position_skill(client)
    url = f"/api/skills/{skill['id']}"

    def steps() -> tuple[bool, bool]:
        view = ok(client.get(url))
        return view["can_undo"], view["can_redo"]

    assert (skill["can_undo"], skill["can_redo"]) == (False, False)  # a first fit is not undoable
    ok(client.post(f"{url}/via-points", json={"phase": 0.5, "position": [0.3, 1.7]}), 201)
    ok(client.post(f"{url}/via-points", json={"phase": 0.25, "position": [0.8, 0.2]}), 201)
    assert steps() == (True, False)
    ok(client.post(f"{url}/via-points/undo"))
    assert steps() == (True, True)
    ok(client.post(f"{url}/via-points/undo"))
    assert steps() == (False, True)
    assert "nothing to undo" in ok(client.post(f"{url}/via-points/undo"), 409)["detail"]
    ok(client.post(f"{url}/via-points/redo"))
    assert steps() == (True, True)
    ok(client.post(f"{url}/via-points", json={"phase": 0.75, "position": [0.1, 0.1]}), 201)
    assert steps() == (True, False)  # a change after an undo drops the undone branch
    assert "nothing to redo" in ok(client.post(f"{url}/via-points/redo"), 409)["detail"]


def test_avoid_obstacles_over_rest_places_via_points_that_one_undo_removes(make_client: MakeClient) -> None:
    client = make_client(simulate=False, seed_examples=True, train_examples=False)
    skill = next(s for s in ok(client.get("/api/skills")) if s["name"] == "pick and place")
    url = f"/api/skills/{skill['id']}/via-points"
    user = ok(client.post(url, json={"phase": 0.85, "position": [0.42, -0.28, 0.82]}), 201)
    before = stored(client, skill["id"])
    for margin in (-0.1, 0.51, "far"):
        response = client.post(f"{url}/avoid-obstacles", json={"margin": margin})
        assert response.status_code == 422 and "margin" in response.text
    assert stored(client, skill["id"]) == before
    result = ok(client.post(f"{url}/avoid-obstacles", json={}))
    assert (
        result["clear"]
        and result["margin"] == 0.03
        and result["gap_before"] < 0 <= 0.03 <= result["gap_after"]
    )
    placed = result["via_points"]
    assert placed and all(v["source"] == "planner" for v in placed)
    assert {v["id"] for v in ok(client.get(url))} == {user["id"], *(v["id"] for v in placed)}
    assert ok(client.post(f"{url}/undo")) == [user]
    reach = next(s for s in ok(client.get("/api/skills")) if s["name"] == "reach to the gap")
    response = client.post(f"/api/skills/{reach['id']}/via-points/avoid-obstacles", json={})
    assert response.status_code == 409 and "the scene has no obstacle" in response.json()["detail"]


def test_every_generate_reports_how_far_the_via_points_bend_the_skill(client: TestClient) -> None:
    skill = fitted_position_skill(client, bends=(0.9, 1.0, 1.1))
    generate = f"/api/skills/{skill['id']}/generate"
    plain = ok(client.post(generate, json={"n_steps": 11}))["departure"]
    assert plain == {
        "peak_sigma": 0.0,
        "phase": plain["phase"],
        "outside_share": 0.0,
        "threshold": 3.0,
        "ask_for_demonstration": False,
    }
    out = ok(client.post(generate, json={"n_steps": GRID}))
    mean, std = np.array(out["mean"][50]), np.array(out["std"][50])
    url = f"/api/skills/{skill['id']}/via-points"
    point = ok(
        client.post(url, json={"phase": 0.5, "position": (mean + np.array([0.0, 1.0 * std[1]])).tolist()}),
        201,
    )
    near = ok(client.post(generate, json={"n_steps": 11}))["departure"]
    assert near["peak_sigma"] == pytest.approx(1.0, rel=0.05) and not near["ask_for_demonstration"]
    ok(
        client.patch(
            f"{url}/{point['id']}", json={"position": (mean + np.array([0.0, 4.0 * std[1]])).tolist()}
        )
    )
    far = ok(client.post(generate, json={"n_steps": 11}))["departure"]
    assert far["peak_sigma"] > 4.0 and far["ask_for_demonstration"] and far["outside_share"] > 0.0
