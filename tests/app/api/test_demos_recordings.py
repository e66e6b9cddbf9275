"""Recordings through the upload route: an .mcap with topic, segments and joints, a zipped LeRobot
dataset, unsafe archives refused, and both formats in the OpenAPI document."""

from __future__ import annotations

import io
import zipfile
from pathlib import Path
from typing import Any

import httpx
import numpy as np
from fastapi.testclient import TestClient

from tests.app.api.conftest import create_skill, ok, stored
from tests.app.io.writers import lerobot_episodes, ros_topics, write_lerobot, write_mcap


def upload(client: TestClient, skill_id: int, filename: str, data: bytes, **params: Any) -> httpx.Response:
    return client.post(
        f"/api/skills/{skill_id}/demonstrations/upload",
        params=params,
        files={"file": (filename, data, "application/octet-stream")},
    )


def values(client: TestClient, skill_id: int, demo_id: int) -> tuple[np.ndarray, np.ndarray]:
    detail = ok(client.get(f"/api/skills/{skill_id}/demonstrations/{demo_id}"))
    return np.asarray(detail["times"]), np.asarray(detail["values"])


def test_an_mcap_upload_with_topic_segments_and_joints(client: TestClient, tmp_path: Path) -> None:
    skill = create_skill(client, n_dims=2)
    topics = ros_topics(n=40)
    data = write_mcap(tmp_path / "pick.mcap", topics).read_bytes()
    params = {
        "topic": "/joint_states",
        "segment": ["0:0.5", "1:1.5"],
        "joints": "wrist,elbow",
        "time_base": "log",
    }
    added = ok(upload(client, skill["id"], "pick.mcap", data, **params), 201)
    assert [d["name"] for d in added] == ["pick /joint_states 0-0.5 s", "pick /joint_states 1-1.5 s"]
    for demo, rows in zip(added, (slice(0, 10), slice(20, 30)), strict=True):
        t, y = values(client, skill["id"], demo["id"])
        np.testing.assert_array_equal(y, topics.joints[rows][:, [2, 1]])
        np.testing.assert_array_equal(t, (topics.joint_log[rows] - topics.joint_log[rows][0]) * 1e-9)


def test_bad_recording_choices_are_422_naming_what_there_is_and_store_nothing(
    client: TestClient, tmp_path: Path
) -> None:
    skill = create_skill(client, n_dims=3)
    data = write_mcap(tmp_path / "pick.mcap", ros_topics(n=20)).read_bytes()
    before = stored(client, skill["id"])
    cases = [
        (
            {"topic": "/camera"},
            "has no topic '/camera'; its topics: /chatter (std_msgs/msg/String), /hand_pose",
        ),
        (
            {"topic": "/joint_states", "joints": "knee"},
            "has no joint 'knee'; its joints: elbow, wrist, shoulder",
        ),
        ({"topic": "/joint_states", "segment": "nine"}, "a segment is START:END in seconds"),
        ({"topic": "/hand_pose"}, "must have 3 columns for this skill"),  # poses are 7-D
    ]
    for params, message in cases:
        response = upload(client, skill["id"], "pick.mcap", data, **params)
        assert response.status_code == 422 and message in response.json()["detail"], (params, response.text)
    response = upload(
        client, skill["id"], "pick.mcap", data, topic="/joint_states", forward_kinematics="/etc/x.xml:right"
    )
    assert response.status_code == 422 and response.json()["detail"][0]["loc"] == [
        "query",
        "forward_kinematics",
    ]
    response = upload(client, skill["id"], "d.csv", b"t,x,y,z\n0,0,0,0\n1,1,1,1\n", topic="/pose")
    assert response.status_code == 422 and "recording options apply to" in response.json()["detail"]
    assert stored(client, skill["id"]) == before


def zipped(root: Path, extra: dict[str, bytes] | None = None) -> bytes:
    buffer = io.BytesIO()
    with zipfile.ZipFile(buffer, "w", zipfile.ZIP_DEFLATED) as archive:
        for path in sorted(root.rglob("*")):
            if path.is_file():
                archive.write(path, f"{root.name}/{path.relative_to(root).as_posix()}")
        for name, data in (extra or {}).items():
            archive.writestr(name, data)
    return buffer.getvalue()


def test_a_zipped_lerobot_dataset_upload(client: TestClient, tmp_path: Path) -> None:
    skill = create_skill(client, n_dims=3)
    episodes = lerobot_episodes([15, 12, 18])
    data = zipped(write_lerobot(tmp_path / "pick_cube", episodes))
    params = {"column": ["observation.state[x,y]", "action[0]"], "episodes": "0,2", "time_base": "frame"}
    added = ok(upload(client, skill["id"], "pick_cube.zip", data, **params), 201)
    assert [(d["name"], d["n_steps"]) for d in added] == [("episode_0000", 15), ("episode_0002", 18)]
    t, y = values(client, skill["id"], added[1]["id"])
    np.testing.assert_array_equal(
        y, np.column_stack([episodes.states[2][:, :2], episodes.actions[2][:, 0]]).astype(float)
    )
    np.testing.assert_array_equal(t, np.arange(18) / episodes.fps)
    response = upload(client, skill["id"], "pick_cube.zip", data, column="observation.velocity")
    assert response.status_code == 422
    assert "its numeric columns: observation.state, action" in response.json()["detail"]


def test_an_archive_with_a_member_outside_it_is_refused(client: TestClient, tmp_path: Path) -> None:
    skill = create_skill(client, n_dims=4)
    data = zipped(write_lerobot(tmp_path / "d", lerobot_episodes([5, 5])), {"../x": b"escaped"})
    response = upload(client, skill["id"], "d.zip", data)
    assert response.status_code == 422
    assert (
        "has the member '../x'; members must be relative paths inside the archive"
        in response.json()["detail"]
    )
    assert ok(client.get(f"/api/skills/{skill['id']}/demonstrations")) == []


def test_the_formats_and_the_recording_parameters_are_published(client: TestClient) -> None:
    skill = create_skill(client)
    response = upload(client, skill["id"], "notes.txt", b"hello")
    assert response.status_code == 415
    assert "upload one of ['.json', '.csv', '.npz', '.mcap', '.zip']" in response.json()["detail"]
    operation = ok(client.get("/openapi.json"))["paths"]["/api/skills/{skill_id}/demonstrations/upload"][
        "post"
    ]
    assert ".mcap" in operation["summary"] and "LeRobot" in operation["summary"]
    assert "sensor_msgs/msg/JointState" in operation["description"] and "`.zip`" in operation["description"]
    parameters = {p["name"]: p for p in operation["parameters"] if p["in"] == "query"}
    assert set(parameters) == {
        "column",
        "episodes",
        "time_base",
        "topic",
        "segment",
        "joints",
        "forward_kinematics",
        "joint_space",
    }
    assert all(p["description"] for p in parameters.values())
    assert parameters["segment"]["schema"]["anyOf"][0]["type"] == "array"
