"""Storage failures answer with a clear 5xx and a JSON message; acknowledged writes stay."""

from __future__ import annotations

import sqlite3
from pathlib import Path

import pytest
from fastapi.testclient import TestClient
from sqlalchemy.exc import OperationalError

from app.api.errors import document_errors, storage_status
from app.main import create_app
from app.settings import Settings
from tests.app.api.conftest import BASE, ok


def test_a_full_disk_is_507_with_a_message_and_keeps_acknowledged_writes(tmp_path: Path) -> None:
    settings = Settings(
        **{**BASE, "db": tmp_path / "full.sqlite3", "simulate": False, "db_max_bytes": 128 * 1024}
    )
    with TestClient(create_app(settings)) as client:
        written(client)


def written(client: TestClient) -> None:
    """Skills created until the SQLite file is full: a 507, and every acknowledged one stored."""
    acknowledged, response = [], None
    for index in range(2000):
        body = {"name": f"skill-{index:03d}-" + "x" * 80, "config": {"kind": "position", "n_dims": 2}}
        response = client.post("/api/skills", json=body)
        if response.status_code != 201:
            break
        acknowledged.append(response.json()["id"])
    assert response is not None and response.status_code == 507, response.text
    assert response.json()["detail"].startswith("the skill store is full")
    assert "database or disk is full" in response.json()["detail"]
    assert len(acknowledged) > 10
    assert [s["id"] for s in ok(client.get("/api/skills"))] == acknowledged


@pytest.mark.parametrize(
    ("message", "status", "start"),
    [
        ("database is locked", 503, "the skill store is busy"),
        ("database disk image is malformed", 503, "the skill store file is damaged"),
        ("file is not a database", 503, "the skill store file is damaged"),
        ("disk I/O error", 503, "the skill store cannot be read or written"),
        ("database or disk is full", 507, "the skill store is full"),
        ("something new", 503, "the skill store failed"),
    ],
)
def test_each_sqlite_failure_has_its_status_and_message(message: str, status: int, start: str) -> None:
    error = OperationalError("SELECT 1", {}, sqlite3.OperationalError(message))
    found, detail = storage_status(error)
    assert found == status and detail.startswith(start)
    assert detail.endswith(f": {message}; nothing was changed by this request")


def test_openapi_declares_both_422_shapes_and_the_storage_errors() -> None:
    schema = create_app().openapi()
    responses = schema["paths"]["/api/skills"]["post"]["responses"]
    assert responses["422"]["content"]["application/json"]["schema"] == {
        "anyOf": [
            {"$ref": "#/components/schemas/HTTPValidationError"},
            {"$ref": "#/components/schemas/ErrorMessage"},
        ]
    }
    for status in ("413", "503", "507"):
        assert responses[status]["content"]["application/json"]["schema"] == {
            "$ref": "#/components/schemas/ErrorMessage"
        }
    assert schema["components"]["schemas"]["ErrorMessage"]["required"] == ["detail"]
    again = dict(schema)
    document_errors(again)  # idempotent on an already documented schema
    assert again["paths"]["/api/skills"]["post"]["responses"]["422"] == responses["422"]
