"""The live simulation through the API (``realtime=False``: the sim steps as fast as it can).

A task-space skill fitted from a synthetic reach is selected, played, paused, moved, slowed,
stopped, corrected and accepted (a via-point of source "correction"), resumed and reset; the
studio also records a taught demonstration. Commands are queued to the simulation's thread, so
the tests poll ``GET /api/sim`` for their effect.
"""

from __future__ import annotations

import sys
from typing import Any

import numpy as np
import pytest
from fastapi.testclient import TestClient

from app.main import create_app
from app.settings import Settings
from app.sim.controller import site_pose
from app.sim.scene import Scene
from tests.app.api.conftest import create_skill, fitted_position_skill, ok, wait_for
from vmp.elementary import minimum_jerk

GOAL = np.array([0.45, -0.25, 0.95])  # [m], in reach of the right hand


@pytest.fixture(scope="module")
def home() -> np.ndarray:
    """(7,) pose of the right hand at the reach scene's home keyframe."""
    return site_pose(Scene.load("reach"), "right")


def reach_demo(home: np.ndarray, duration: float = 2.0, n: int = 60) -> dict[str, Any]:
    """A minimum-jerk reach from the home pose to GOAL, holding the home orientation."""
    t = np.linspace(0.0, duration, n)
    s = t / duration
    blend = minimum_jerk(s)
    positions = home[:3] + blend[:, None] * (GOAL - home[:3])
    poses = np.hstack([positions, np.tile(home[3:], (n, 1))])
    return {"name": "reach", "times": t.tolist(), "values": poses.tolist()}


def taskspace_skill(client: TestClient, home: np.ndarray) -> dict[str, Any]:
    skill = create_skill(client, "reach", kind="taskspace", n_dims=3, n_kernels=8, elementary="minjerk")
    ok(
        client.post(f"/api/skills/{skill['id']}/demonstrations", json={"demonstrations": [reach_demo(home)]}),
        201,
    )
    return ok(client.post(f"/api/skills/{skill['id']}/fit"))


def state(client: TestClient) -> dict[str, Any]:
    return ok(client.get("/api/sim"))


def until(client: TestClient, what: str, check: Any) -> dict[str, Any]:
    """The sim state once ``check(state)`` holds."""
    return wait_for(lambda: (lambda s: s if check(s) else None)(state(client)), what=what)


def test_play_pause_seek_speed_stop_correct_accept_reset(sim_client: TestClient, home: np.ndarray) -> None:
    client = sim_client
    skill = taskspace_skill(client, home)
    generated = ok(client.post(f"/api/skills/{skill['id']}/generate", json={"n_steps": 11}))
    np.testing.assert_allclose(generated["poses"], generated["mean"])
    np.testing.assert_allclose(np.array(generated["positions"]), np.array(generated["mean"])[:, :3])
    np.testing.assert_allclose(generated["positions"][-1], GOAL, atol=1e-9)

    selected = ok(client.post("/api/sim/select", json={"skill_id": skill["id"]}))
    assert selected["skill_id"] == skill["id"] and selected["arm"] == "right" and selected["phase"] == 1.0
    ok(client.post("/api/sim/speed", json={"factor": 0.5}))

    ok(client.post("/api/sim/play"))
    until(client, "playing", lambda s: s["state"] == "playing" and s["phase"] < 1.0)
    paused = ok(client.post("/api/sim/pause"))  # a command returns the state after it
    assert paused["state"] == "paused" and 0.0 < paused["phase"] < 1.0
    assert state(client)["phase"] == paused["phase"]  # the phase is frozen

    sought = ok(client.post("/api/sim/seek", json={"phase": 0.5}))
    assert (sought["state"], sought["phase"]) == ("paused", 0.5)
    held = ok(client.post("/api/sim/stop"))
    assert (held["state"], held["phase"]) == ("holding", 0.5)

    hand = np.array(held["hand_pose"])
    target = hand[:3] + np.array([0.0, 0.02, 0.02])
    corrected = ok(
        client.post("/api/sim/correct", json={"position": target.tolist(), "orientation": hand[3:].tolist()})
    )
    assert (corrected["state"], corrected["phase"]) == ("holding", 0.5)
    until(
        client,
        "the hand at the correction",
        lambda s: s["state"] == "holding" and np.linalg.norm(np.array(s["hand_pose"][:3]) - target) < 3e-3,
    )

    point = ok(client.post("/api/sim/accept", json={"tolerance": 0.0}), 201)
    assert point["phase"] == 0.5 and point["source"] == "correction" and point["position_sigma"] == 0.0
    assert np.linalg.norm(np.array(point["position"]) - target) < 3e-3
    assert ok(client.get(f"/api/skills/{skill['id']}/via-points")) == [point]
    planned = ok(client.post(f"/api/skills/{skill['id']}/generate", json={"n_steps": 101}))
    assert planned["phase"][50] == 0.5
    np.testing.assert_allclose(planned["positions"][50], point["position"], atol=1e-9)

    assert ok(client.post("/api/sim/speed", json={"factor": 4.0}))["phase"] == 0.5
    assert ok(client.post("/api/sim/resume"))["state"] == "playing"
    until(client, "finished", lambda s: s["state"] == "finished")

    def executions() -> list[tuple[str, str]]:
        return [(e["kind"], e["outcome"]) for e in ok(client.get(f"/api/skills/{skill['id']}/executions"))]

    wait_for(
        lambda: executions() == [("play", "stopped"), ("play", "success")],
        what="the stopped and the successful play",
    )

    reset = ok(client.post("/api/sim/reset"))
    assert (reset["state"], reset["phase"], reset["resets"]) == ("reset", 1.0, 0)
    assert "holding" in ok(client.post("/api/sim/accept"), 409)["detail"]


def test_bad_sim_commands_are_rejected(sim_client: TestClient, home: np.ndarray) -> None:
    client = sim_client
    skill = taskspace_skill(client, home)
    ok(client.post("/api/sim/select", json={"skill_id": skill["id"]}))
    before = state(client)
    for path, text in (
        ("seek", '{"phase": 1.5}'),
        ("seek", '{"phase": -0.5}'),
        ("seek", '{"phase": NaN}'),
        ("seek", "{}"),
        ("speed", '{"factor": 0}'),
        ("speed", '{"factor": 11}'),
        ("speed", '{"factor": Infinity}'),
        ("correct", '{"position": [0.4, -0.2], "orientation": [1, 0, 0, 0]}'),
        ("correct", '{"position": [0.4, -0.2, 0.9], "orientation": [1, 0, 0]}'),
        ("correct", '{"position": [0.4, NaN, 0.9], "orientation": [1, 0, 0, 0]}'),
        ("accept", '{"tolerance": -1}'),
        ("select", '{"skill_id": "one"}'),
    ):
        response = client.post(f"/api/sim/{path}", content=text, headers={"content-type": "application/json"})
        assert response.status_code == 422, (path, text, response.text)
    assert client.post("/api/sim/select", json={"skill_id": 999}).status_code == 404
    after = state(client)
    assert (after["skill_id"], after["phase"], after["state"]) == (
        before["skill_id"],
        before["phase"],
        before["state"],
    )
    assert client.post("/api/sim/accept").status_code == 409  # idle, not holding

    unfitted = create_skill(client, "unfitted", kind="taskspace", n_dims=3)
    assert (
        "not fitted" in ok(client.post("/api/sim/select", json={"skill_id": unfitted["id"]}), 409)["detail"]
    )
    position = fitted_position_skill(client)
    ok(client.post("/api/sim/select", json={"skill_id": position["id"]}))
    assert "generalizer" in ok(client.post("/api/sim/play"), 409)["detail"]


def test_teach_by_dragging_records_a_demonstration(sim_client: TestClient, home: np.ndarray) -> None:
    client = sim_client
    skill = taskspace_skill(client, home)
    started = ok(client.post("/api/sim/teach/start", json={"skill_id": skill["id"]}))
    assert started["recording"] and started["skill_id"] == skill["id"]
    target = home[:3] + np.array([0.0, 0.0, -0.05])
    ok(client.post("/api/sim/correct", json={"position": target.tolist(), "orientation": home[3:].tolist()}))
    # closer than the assertion below: the last recorded sample is up to a snapshot older
    until(client, "the dragged hand", lambda s: np.linalg.norm(np.array(s["hand_pose"][:3]) - target) < 2e-3)
    demo = ok(client.post("/api/sim/teach/stop", json={"name": "taught"}), 201)
    assert demo["name"] == "taught" and demo["source"] == "teach" and demo["n_steps"] >= 2
    assert not state(client)["recording"]
    recorded = ok(client.get(f"/api/skills/{skill['id']}/demonstrations/{demo['id']}"))
    values = np.array(recorded["values"])
    assert values.shape == (demo["n_steps"], 7)
    assert np.linalg.norm(values[-1, :3] - target) < 5e-3
    assert "no recording" in ok(client.post("/api/sim/teach/stop"), 409)["detail"]


def test_without_a_simulation_every_sim_route_is_409(client: TestClient) -> None:
    skill = fitted_position_skill(client)
    assert "without a simulation" in ok(client.get("/api/sim"), 409)["detail"]
    for path, body in (
        ("select", {"skill_id": skill["id"]}),
        ("play", None),
        ("pause", None),
        ("stop", None),
        ("resume", None),
        ("reset", None),
        ("seek", {"phase": 0.5}),
        ("speed", {"factor": 2}),
        ("correct", {"position": [0.4, -0.2, 0.9], "orientation": [1, 0, 0, 0]}),
        ("accept", None),
        ("teach/start", {"skill_id": skill["id"]}),
        ("teach/stop", None),
    ):
        assert client.post(f"/api/sim/{path}", json=body).status_code == 409, path


def test_the_server_leaves_the_interpreter_switch_interval_alone(tmp_path) -> None:
    """No process-wide GIL tuning: the simulation's thread lives with the default interval."""
    before = sys.getswitchinterval()
    settings = Settings(db=tmp_path / "s.db", viser_port=None, seed_examples=False, realtime=True)
    with TestClient(create_app(settings)) as client:
        assert ok(client.get("/api/sim"))["state"] == "idle"
        assert sys.getswitchinterval() == before
