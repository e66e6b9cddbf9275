"""The export routes through the real app and a real SQLite store: a skill's motion for a robot
(task-space files, joints, ROS 2 MCAP) and the last run's execution log."""

from __future__ import annotations

import csv
import io
from typing import Any

import numpy as np
import pytest
from fastapi.testclient import TestClient
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory

from app.seed import EXAMPLES
from tests.app.api.conftest import create_skill, ok, wait_for


def reach_skill(client: TestClient) -> dict[str, Any]:
    """The bundled reach to the gap, uploaded and fitted through the API."""
    skill = ok(
        client.post(
            "/api/skills",
            json={
                "name": "reach to the gap",
                "config": {"kind": "taskspace", "n_kernels": 20},
                "scene": "reach",
            },
        ),
        201,
    )
    with np.load(EXAMPLES) as data:
        demos = [
            {"name": f"reach {i}", "times": t.tolist(), "values": poses.tolist()}
            for i, (t, poses) in enumerate(zip(data["reach_times"], data["reach_poses"], strict=True))
        ]
    ok(client.post(f"/api/skills/{skill['id']}/demonstrations", json={"demonstrations": demos}), 201)
    return ok(client.post(f"/api/skills/{skill['id']}/fit"))


def topics(content: bytes) -> dict[str, list[Any]]:
    """Decoded messages of an MCAP file by topic."""
    reader = make_reader(io.BytesIO(content), decoder_factories=[DecoderFactory()])
    out: dict[str, list[Any]] = {}
    for _, channel, _, decoded in reader.iter_decoded_messages():
        out.setdefault(channel.topic, []).append(decoded)
    return out


@pytest.fixture
def reach(client: TestClient) -> dict[str, Any]:
    return reach_skill(client)


def test_every_format_downloads_what_the_service_exports(client: TestClient, reach: dict[str, Any]) -> None:
    exports = client.app.state.studio.exports
    motion, joints = exports.motion(reach["id"], 20.0), exports.joints(reach["id"], 20.0)
    n = len(motion.time)
    response = client.get(f"/api/skills/{reach['id']}/export", params={"format": "csv", "rate": 20})
    assert response.status_code == 200 and response.headers["content-type"].startswith("text/csv")
    assert response.headers["content-disposition"] == 'attachment; filename="reach_to_the_gap.csv"'
    table = np.array(list(csv.reader(io.StringIO(response.text)))[1:], dtype=float)
    np.testing.assert_array_equal(table[:, 2:9], motion.mean)
    response = client.get(f"/api/skills/{reach['id']}/export", params={"format": "joints-csv", "rate": 20})
    assert response.headers["content-disposition"] == 'attachment; filename="reach_to_the_gap_joints.csv"'
    assert response.headers["x-ik-within-tolerance"] == "true"
    assert response.headers["x-ik-report"] == joints.report.summary()
    table = np.array(list(csv.reader(io.StringIO(response.text)))[1:], dtype=float)
    np.testing.assert_array_equal(table[:, 2:9], joints.positions)
    response = client.get(
        f"/api/skills/{reach['id']}/export",
        params={"format": "mcap", "rate": 20, "kind": "sample", "seed": 4},
    )
    assert response.headers["content-type"] == "application/x-mcap"
    assert response.headers["content-disposition"] == 'attachment; filename="reach_to_the_gap_sample_4.mcap"'
    messages = topics(response.content)
    assert {topic: len(m) for topic, m in messages.items()} == {
        "/skill/pose": n,
        "/skill/path": 1,
        "/skill/joint_trajectory": 1,
        "/skill/joint_states": n,
    }
    sample = exports.motion(reach["id"], 20.0, "sample", 4).mean
    np.testing.assert_array_equal(
        [[m.pose.position.x, m.pose.orientation.w] for m in messages["/skill/pose"]], sample[:, [0, 3]]
    )
    for fmt, media in (
        ("npz", "application/octet-stream"),
        ("json", "application/json"),
        ("joints-npz", "application/octet-stream"),
        ("joints-json", "application/json"),
    ):
        response = client.get(f"/api/skills/{reach['id']}/export", params={"format": fmt})
        assert response.status_code == 200 and response.headers["content-type"].startswith(media), fmt


@pytest.mark.parametrize(
    ("params", "where"),
    [
        ({"format": "xlsx"}, "format"),
        ({"rate": 0}, "rate"),
        ({"rate": 1001}, "rate"),
        ({"rate": "fast"}, "rate"),
        ({"kind": "median"}, "kind"),
        ({"seed": -1}, "seed"),
        ({"rat": 50}, "rat"),
    ],
)
def test_a_bad_query_is_a_422_naming_the_parameter(
    client: TestClient, reach: dict[str, Any], params: dict, where: str
) -> None:
    response = client.get(f"/api/skills/{reach['id']}/export", params=params)
    assert response.status_code == 422, response.text
    assert response.json()["detail"][0]["loc"] == ["query", where]


def test_too_many_poses_and_position_skills_are_refused_with_the_reason(client: TestClient) -> None:
    skill = create_skill(client, "slow path")
    t = np.linspace(0.0, 20.0, 40)
    demo = {"name": "line", "times": t.tolist(), "values": np.column_stack([t, t**2]).tolist()}
    ok(client.post(f"/api/skills/{skill['id']}/demonstrations", json={"demonstrations": [demo]}), 201)
    ok(client.post(f"/api/skills/{skill['id']}/fit"))
    detail = ok(client.get(f"/api/skills/{skill['id']}/export", params={"rate": 600}), 422)["detail"]
    assert (
        "600 Hz * 20 s gives 12001 poses; an export holds at most 10000: choose a rate of at most 499.95 Hz"
        in detail
    )
    for fmt in ("joints-csv", "mcap"):
        detail = ok(client.get(f"/api/skills/{skill['id']}/export", params={"format": fmt}), 409)["detail"]
        assert "'slow path' is a position skill" in detail, fmt
    assert client.get(f"/api/skills/{skill['id']}/export").status_code == 200  # task-space csv of its values
    assert (
        "not fitted yet"
        in ok(client.get(f"/api/skills/{create_skill(client, 'new')['id']}/export"), 409)["detail"]
    )
    assert ok(client.get("/api/skills/999/export"), 404)["detail"] == "no skill with id 999"


def test_the_last_run_is_409_without_a_simulation(client: TestClient) -> None:
    assert "without a simulation" in ok(client.get("/api/sim/last-run"), 409)["detail"]


def test_the_last_run_downloads_as_mcap_after_a_play(sim_client: TestClient) -> None:
    client = sim_client
    skill = reach_skill(client)
    assert "no run of a skill has been recorded yet" in ok(client.get("/api/sim/last-run"), 409)["detail"]
    ok(client.post("/api/sim/select", json={"skill_id": skill["id"]}))
    ok(client.post("/api/sim/play"))
    wait_for(
        lambda: ok(client.get(f"/api/skills/{skill['id']}/executions"))[-1]["outcome"] == "success",
        what="the reach",
    )
    response = client.get("/api/sim/last-run")
    assert response.status_code == 200 and response.headers["content-type"] == "application/x-mcap"
    assert response.headers["content-disposition"] == f'attachment; filename="run_skill{skill["id"]}.mcap"'
    messages = topics(response.content)
    n = len(messages["/joint_states"])
    assert n > 60  # 2.57 s at 30 snapshots per second
    assert {topic: len(m) for topic, m in messages.items()} == {
        topic: n
        for topic in (
            "/joint_states",
            "/left/hand_pose",
            "/right/hand_pose",
            "/right/planned_pose",
            "/left/wrist_wrench",
            "/right/wrist_wrench",
        )
    }
