"""Every HTTP response says how long the server took: ``Server-Timing: app;dur=<ms>``."""

from __future__ import annotations

import re

from fastapi.testclient import TestClient

DURATION = re.compile(r"^app;dur=(\d+\.\d{3})$")


def test_answers_and_errors_carry_one_server_timing_header(client: TestClient) -> None:
    for response, status in (
        (client.get("/api/skills"), 200),
        (client.get("/api/skills/999"), 404),
        (client.post("/api/skills", json={"name": ""}), 422),
    ):
        assert response.status_code == status
        values = response.headers.get_list("server-timing")
        assert len(values) == 1, values
        match = DURATION.match(values[0])
        assert match is not None, values[0]
        assert 0.0 < float(match.group(1)) < 60_000.0
