"""Chapter-5 tasks in the live simulation, through the service and the REST API."""

from __future__ import annotations

import numpy as np
import pytest
from fastapi.testclient import TestClient

from app.errors import ConflictError, NotFoundError
from app.main import create_app
from app.settings import Settings
from tests.support.waiting import wait_for


@pytest.fixture
def client(tmp_path):
    settings = Settings(db=tmp_path / "s.db", viser_port=None, train_examples=False)
    with TestClient(create_app(settings)) as client:
        yield client


def test_docking_task_follows_a_target_moved_through_the_api(client):
    studio = client.app.state.studio
    state = client.post("/api/sim/task/start", json={"name": "docking"}).json()
    assert state["task"] == "docking" and state["scene"] == "reach"
    with pytest.raises(ConflictError, match="task 'docking' is running"):
        studio.simulation().play()
    assert client.post("/api/sim/play").status_code == 409
    target = np.array(state["leader_pose"])
    target[:3] += [0.0, -0.05, 0.03]
    assert client.post("/api/sim/task/leader", json={"pose": target.tolist()}).status_code == 200

    def docked() -> bool:
        readout = client.get("/api/sim").json()["readout"]
        return readout["target_position_error"] < 0.01

    wait_for(docked, timeout=60)
    push = {"body": "right_forearm", "force": [0.0, 0.0, 20.0], "duration": 0.2}
    assert client.post("/api/sim/task/push", json=push).status_code == 200
    assert client.post("/api/sim/task/push", json={**push, "body": "nothing"}).status_code == 422
    state = client.post("/api/sim/task/stop").json()
    assert state["task"] is None and state["scene"] == "reach"
    assert client.post("/api/sim/select", json={"skill_id": 1}).status_code == 200  # skills again


def test_unknown_tasks_and_task_commands_without_a_task_are_refused(client):
    studio = client.app.state.studio
    with pytest.raises(NotFoundError, match="unknown task"):
        studio.simulation().start_task("juggling")
    assert client.post("/api/sim/task/stop").status_code == 409
    assert client.post("/api/sim/task/leader", json={"pose": [0, 0, 1, 1, 0, 0, 0]}).status_code == 409
    assert client.post("/api/sim/task/start", json={"name": "juggling"}).status_code == 422


def test_bimanual_leader_via_point_through_the_api_keeps_the_follower_on_the_leader(client):
    state = client.post("/api/sim/task/start", json={"name": "bimanual"}).json()
    sim = client.app.state.studio.simulation()
    seen: list[tuple[float, np.ndarray]] = []
    sim.on_snapshot(lambda s: seen.append((s.status.phase, s.status.leader_pose)))
    # the carrying skill at x = 0.5 (minimum jerk: half way) lifted by 6 cm
    lifted = np.array(state["leader_pose"][:3]) + 0.5 * np.array([0.05, 0.0, -0.08]) + [0.0, 0.0, 0.06]
    body = {"phase": 0.5, "position": lifted.tolist()}
    response = client.post("/api/sim/task/via-point", json=body)
    assert response.status_code == 200, response.text
    wait_for(lambda: any(phase < 0.5 for phase, _ in seen), timeout=60)
    phase, leader = min(seen, key=lambda item: abs(item[0] - 0.5))
    assert abs(phase - 0.5) < 0.02 and np.linalg.norm(leader[:3] - lifted) < 0.005
    assert client.post("/api/sim/task/via-point", json={"phase": 0.5}).status_code == 422
    client.post("/api/sim/task/stop")
    assert client.post("/api/sim/task/start", json={"name": "docking"}).status_code == 200
    assert client.post("/api/sim/task/via-point", json=body).status_code == 409
