"""GET /api/sim/task/{name}/leader: which of a task's two moving things leads, with the evidence."""

from __future__ import annotations

import pytest
from fastapi.testclient import TestClient

from app.sim.leader_choice import decide_task_leader
from tests.app.api.conftest import ok


def test_the_bimanual_leader_is_the_left_hand_with_its_evidence(client: TestClient) -> None:
    body = ok(client.get("/api/sim/task/bimanual/leader"))
    choice = decide_task_leader("bimanual")
    assert body == {
        "names": ["left hand", "right hand"],
        "spreads": pytest.approx(list(choice.spreads)),
        "ratio": pytest.approx(choice.ratio),
        "factor": 2.0,
        "leader": "left hand",
        "follower": "right hand",
        "decided": True,
        "orientation_spread": pytest.approx(choice.orientation_spread),
        "n_demos": 6,
        "summary": choice.summary(),
    }
    assert body["spreads"][0] < 0.005 < 0.05 < body["spreads"][1]


def test_board_wiping_and_docking(client: TestClient) -> None:
    wiping = ok(client.get("/api/sim/task/board-wiping/leader"))
    assert (wiping["leader"], wiping["follower"], wiping["orientation_spread"]) == ("board", "hand", None)
    docking = ok(client.get("/api/sim/task/docking/leader"))
    assert (docking["leader"], docking["decided"]) == (None, False)
    assert docking["summary"].startswith("Leader: undecided")


def test_tasks_without_a_leader_to_decide_are_422(client: TestClient) -> None:
    assert "no two moving things" in ok(client.get("/api/sim/task/compliant-wiping/leader"), 422)["detail"]
    ok(client.get("/api/sim/task/juggling/leader"), 422)
    assert (
        "no scene for the task 'board-wiping'"
        in ok(client.get("/api/sim/task/board-wiping/leader", params={"robot": "aloha"}), 422)["detail"]
    )
