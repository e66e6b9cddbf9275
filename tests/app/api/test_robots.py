"""Robots chosen at run time over REST: the catalogue, ALOHA's scenes and a skill taught on ALOHA.

ALOHA's model is read from the installed ``gym-aloha`` package (``make robots``); the tests that
load it are skipped where it is not installed (CI installs it).
"""

from __future__ import annotations

import importlib.util
from typing import Any

import numpy as np
import pytest
from fastapi.testclient import TestClient

from app.sim.controller import site_pose
from app.sim.scene import Scene
from tests.app.api.conftest import create_skill, ok, wait_for
from vmp.elementary import minimum_jerk

needs_aloha = pytest.mark.skipif(
    importlib.util.find_spec("gym_aloha") is None, reason="gym-aloha is not installed (make robots)"
)
#: Where ALOHA's left gripper goes: 10 cm inwards, 5 cm towards the front, 15 cm down [m].
SHIFT = np.array([0.1, -0.05, -0.15])
#: Distance [m] within which the gripper settles on a target: gym-aloha's joints have dry friction
#: of 30-60 N m against servo gains of 20-1600 N m/rad, which leaves 2-4 mm (measured 3 mm).
SETTLED = 6e-3


def state(client: TestClient) -> dict[str, Any]:
    return ok(client.get("/api/sim"))


def until(client: TestClient, what: str, check: Any) -> dict[str, Any]:
    return wait_for(lambda: (lambda s: s if check(s) else None)(state(client)), what=what)


def test_the_catalogue_lists_each_robot_with_its_scenes_and_arms(sim_client: TestClient) -> None:
    robots = {r["name"]: r for r in ok(sim_client.get("/api/sim/robots"))}
    assert {"reach", "bimanual", "wiping"} <= set(robots["humanoid"]["scenes"])
    assert robots["humanoid"]["arms"] == ["left", "right"] and robots["humanoid"]["missing"] is None
    aloha = robots["aloha"]
    assert aloha["scenes"] == ["aloha/bimanual", "aloha/reach"] and aloha["arms"] == ["left", "right"]
    installed = importlib.util.find_spec("gym_aloha") is not None
    assert (aloha["missing"] is None) == installed
    if not installed:
        assert "gym-aloha" in aloha["missing"]


def test_bad_scenes_and_robots_are_rejected_and_the_scene_stays(sim_client: TestClient) -> None:
    before = state(sim_client)["scene"]
    for body in ({"scene": "../reach"}, {"scene": "/etc/passwd"}, {"scene": "Aloha/Reach"}, {}):
        assert sim_client.post("/api/sim/scene", json=body).status_code == 422, body
    unknown = ok(sim_client.post("/api/sim/scene", json={"scene": "aloha/kitchen"}), 422)["detail"]
    assert "aloha/kitchen" in unknown and "aloha/reach" in unknown
    no_task = ok(sim_client.post("/api/sim/task/start", json={"name": "docking", "robot": "aloha"}), 422)
    assert "no scene for the task 'docking'" in no_task["detail"]
    assert state(sim_client)["scene"] == before


@needs_aloha
def test_a_skill_taught_on_aloha_plays_stops_corrects_and_records_there(sim_client: TestClient) -> None:
    client = sim_client
    loaded = ok(client.post("/api/sim/scene", json={"scene": "aloha/reach"}))
    assert loaded["scene"] == "aloha/reach" and loaded["skill_id"] is None
    home = site_pose(Scene.load("aloha/reach"), "left")
    t = np.linspace(0.0, 2.0, 60)
    positions = home[:3] + minimum_jerk(t / 2.0)[:, None] * SHIFT
    demo = {
        "name": "down",
        "times": t.tolist(),
        "values": np.hstack([positions, np.tile(home[3:], (60, 1))]).tolist(),
    }
    skill = create_skill(client, "aloha reach", kind="taskspace", n_dims=3, n_kernels=8, elementary="minjerk")
    ok(client.patch(f"/api/skills/{skill['id']}", json={"scene": "aloha/reach", "arm": "left"}))
    ok(client.post(f"/api/skills/{skill['id']}/demonstrations", json={"demonstrations": [demo]}), 201)
    ok(client.post(f"/api/skills/{skill['id']}/fit"))

    selected = ok(client.post("/api/sim/select", json={"skill_id": skill["id"]}))
    assert (selected["scene"], selected["arm"]) == ("aloha/reach", "left")
    ok(client.post("/api/sim/play"))
    until(client, "halfway", lambda s: s["state"] == "playing" and s["phase"] < 0.5)
    held = ok(client.post("/api/sim/stop"))
    hand = np.array(held["hand_pose"])
    target = hand[:3] + np.array([0.0, 0.03, 0.0])  # 3 cm sideways, out of the demonstrated plane
    ok(client.post("/api/sim/correct", json={"position": target.tolist(), "orientation": hand[3:].tolist()}))
    until(
        client,
        "the gripper at the correction",
        lambda s: np.linalg.norm(np.array(s["hand_pose"][:3]) - target) < SETTLED,
    )
    point = ok(client.post("/api/sim/accept", json={"tolerance": 0.0}), 201)
    assert point["source"] == "correction" and point["phase"] == held["phase"]
    ok(client.post("/api/sim/speed", json={"factor": 4.0}))
    ok(client.post("/api/sim/resume"))
    until(client, "finished", lambda s: s["state"] == "finished")
    goal = home[:3] + SHIFT
    until(  # mink tracks ALOHA's 6 joints onto the goal (the hand lags the 4x playback at first)
        client,
        "the gripper at the goal",
        lambda s: np.linalg.norm(np.array(s["hand_pose"][:3]) - goal) < SETTLED,
    )

    started = ok(client.post("/api/sim/teach/start", json={"skill_id": skill["id"]}))
    assert started["recording"] and started["scene"] == "aloha/reach"
    dragged = goal + np.array([0.0, 0.0, 0.05])
    ok(client.post("/api/sim/correct", json={"position": dragged.tolist(), "orientation": home[3:].tolist()}))
    until(
        client,
        "the dragged gripper",
        lambda s: np.linalg.norm(np.array(s["hand_pose"][:3]) - dragged) < SETTLED,
    )
    taught = ok(client.post("/api/sim/teach/stop", json={"name": "taught on aloha"}), 201)
    values = np.array(ok(client.get(f"/api/skills/{skill['id']}/demonstrations/{taught['id']}"))["values"])
    # the stored motion rises from the goal to the dragged pose (a 5 cm step: the first sample kept,
    # past the recorder's motion threshold, may already lie far along it)
    assert np.linalg.norm(values[-1, :3] - dragged) < SETTLED + 2e-3
    assert values[:, 2].min() > goal[2] - SETTLED and values[-1, 2] - goal[2] > 0.04


@needs_aloha
def test_the_bimanual_task_runs_on_aloha_with_the_right_arm_following_the_left(
    sim_client: TestClient,
) -> None:
    started = ok(sim_client.post("/api/sim/task/start", json={"name": "bimanual", "robot": "aloha"}))
    assert (started["scene"], started["task"]) == ("aloha/bimanual", "bimanual")
    done = until(sim_client, "the carry finished", lambda s: s["state"] == "finished")
    readout = done["readout"]
    # the right gripper keeps its home pose in the left gripper's frame: the bar stays held
    assert readout["relative_position_error"] < 0.01 and readout["relative_orientation_error"] < 0.05
    assert readout["board_z"] < 0.30823 - 0.07  # the bar was lowered (the carry skill: 8 cm)
    assert done["resets"] == 0


@needs_aloha
def test_a_humanoid_skill_replayed_on_aloha_says_where_it_is_out_of_reach(sim_client: TestClient) -> None:
    from tests.app.api.test_sim import taskspace_skill

    client = sim_client
    skill = taskspace_skill(client, site_pose(Scene.load("reach"), "right"))
    ok(client.patch(f"/api/skills/{skill['id']}", json={"scene": "reach"}))  # taught on the humanoid
    own = ok(client.post("/api/sim/select", json={"skill_id": skill["id"]}))
    assert (own["scene"], own["arm"], own["out_of_reach"]) == ("reach", "right", None)
    # the humanoid's reach runs 0.95 m above the floor: far above ALOHA's table and arms
    there = ok(
        client.post("/api/sim/select", json={"skill_id": skill["id"], "scene": "aloha/reach", "arm": "right"})
    )
    assert (there["scene"], there["arm"]) == ("aloha/reach", "right")
    assert there["out_of_reach"].startswith("the right arm of aloha/reach does not reach the motion")
    assert "out of reach" in there["out_of_reach"] and "phase" in there["out_of_reach"]
    assert ok(client.post("/api/sim/play"))["state"] == "playing"  # it plays as far as the arm reaches
    back = ok(client.post("/api/sim/select", json={"skill_id": skill["id"]}))
    assert (back["scene"], back["out_of_reach"]) == ("reach", None)
