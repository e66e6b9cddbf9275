"""Ids of via-points and skills: stable for the life of the row, kept by undo and redo, never reused."""

from __future__ import annotations

from fastapi.testclient import TestClient
from sqlalchemy import create_engine, select, update

from app.store import ViaPointRevision, parse_location
from tests.app.api.conftest import create_skill, fitted_position_skill, ok


def test_a_via_point_keeps_its_id_when_others_change(client: TestClient) -> None:
    skill = fitted_position_skill(client)
    url = f"/api/skills/{skill['id']}/via-points"
    first, middle, third = (
        ok(client.post(url, json={"phase": phase, "position": [phase, 1.0]}), 201)
        for phase in (0.1, 0.2, 0.3)
    )
    assert client.delete(f"{url}/{middle['id']}").status_code == 204
    assert ok(client.patch(f"{url}/{third['id']}", json={"position": [9.0, 9.0]}))["id"] == third["id"]
    assert [(p["id"], p["phase"], p["position"]) for p in ok(client.get(url))] == [
        (third["id"], 0.3, [9.0, 9.0]),
        (first["id"], 0.1, [0.1, 1.0]),
    ]
    moved = ok(client.patch(f"{url}/{first['id']}", json={"phase": 0.5}))  # a new phase, the same point
    assert (moved["id"], moved["phase"], moved["position"]) == (first["id"], 0.5, [0.1, 1.0])


def test_undo_and_redo_restore_points_under_their_ids(client: TestClient) -> None:
    skill = fitted_position_skill(client)
    url = f"/api/skills/{skill['id']}/via-points"
    first = ok(client.post(url, json={"phase": 0.25, "position": [0.5, 0.5]}), 201)
    second = ok(client.post(url, json={"phase": 0.75, "position": [0.2, 0.8]}), 201)
    swapped = ok(client.patch(f"{url}/{first['id']}", json={"phase": 0.5}))
    assert client.delete(f"{url}/{second['id']}").status_code == 204
    undone = ok(client.post(f"{url}/undo"))  # the deleted point is back under its id
    assert [(p["id"], p["phase"]) for p in undone] == [(second["id"], 0.75), (first["id"], 0.5)]
    undone = ok(client.post(f"{url}/undo"))  # and the moved one at its old phase
    assert [(p["id"], p["phase"]) for p in undone] == [(second["id"], 0.75), (first["id"], 0.25)]
    redone = ok(client.post(f"{url}/redo"))
    assert [(p["id"], p["phase"]) for p in redone] == [(second["id"], 0.75), (swapped["id"], 0.5)]
    assert ok(client.get(url)) == redone


def test_ids_of_deleted_skills_and_via_points_are_never_reused(client: TestClient) -> None:
    skill = fitted_position_skill(client)
    url = f"/api/skills/{skill['id']}/via-points"
    point = ok(client.post(url, json={"phase": 0.5, "position": [0.1, 0.2]}), 201)
    assert client.delete(f"{url}/{point['id']}").status_code == 204
    assert ok(client.post(url, json={"phase": 0.5, "position": [0.1, 0.2]}), 201)["id"] > point["id"]
    other = create_skill(client, "other")
    assert client.delete(f"/api/skills/{other['id']}").status_code == 204
    assert create_skill(client, "newer")["id"] > other["id"]


def test_undo_to_a_revision_written_without_ids_restores_the_points_under_new_ids(client: TestClient) -> None:
    skill = fitted_position_skill(client)
    url = f"/api/skills/{skill['id']}/via-points"
    first = ok(client.post(url, json={"phase": 0.25, "position": [0.5, 0.5]}), 201)
    second = ok(client.post(url, json={"phase": 0.75, "position": [0.2, 0.8]}), 201)
    engine = create_engine(parse_location(client.app.state.settings.db).url)
    with engine.begin() as connection:  # as schema version 1 wrote them: the first point without id
        for row in connection.execute(select(ViaPointRevision.id, ViaPointRevision.points)).all():
            points = [{k: v for k, v in p.items() if k != "id" or i > 0} for i, p in enumerate(row.points)]
            connection.execute(
                update(ViaPointRevision).where(ViaPointRevision.id == row.id).values(points=points)
            )
    engine.dispose()
    (restored,) = ok(client.post(f"{url}/undo"))
    assert (restored["phase"], restored["position"]) == (0.25, [0.5, 0.5])
    assert restored["id"] > second["id"] > first["id"]
