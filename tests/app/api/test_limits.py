"""Every route's request body is limited as it streams: declared, chunked or lying about its length."""

from __future__ import annotations

import json
from collections.abc import Iterator

import httpx

from app.main import serve_in_thread
from app.settings import Settings
from tests.app.api.conftest import BASE, MakeClient, ok

LIMIT = 4096


def skill_body(padding: int) -> bytes:
    """A valid create-skill body made ``padding`` bytes longer by JSON whitespace."""
    body = {"name": "padded", "config": {"kind": "position", "n_dims": 2, "n_kernels": 5}}
    return json.dumps(body).encode() + b" " * padding


def test_a_declared_body_over_the_limit_is_413_on_every_route(make_client: MakeClient) -> None:
    client = make_client(simulate=False, max_body_bytes=LIMIT)
    headers = {"content-type": "application/json"}
    response = client.post("/api/skills", content=skill_body(LIMIT), headers=headers)
    assert response.status_code == 413
    assert response.json() == {"detail": f"the request body is larger than the limit of {LIMIT} bytes"}
    train = client.post("/api/generalizers/1/train", content=b"[" + b"0," * LIMIT + b"0]", headers=headers)
    assert train.status_code == 413  # refused before routing: no 404 for the unknown generalizer
    assert ok(client.get("/api/skills")) == []
    assert ok(client.post("/api/skills", content=skill_body(100), headers=headers), 201)["name"] == "padded"


def test_a_body_longer_than_its_content_length_is_refused(make_client: MakeClient) -> None:
    client = make_client(simulate=False, max_body_bytes=LIMIT)
    body = skill_body(0)
    lying = {"content-type": "application/json", "content-length": str(len(body) - 10)}
    response = client.post("/api/skills", content=body, headers=lying)
    assert response.status_code == 400 and "longer than its Content-Length" in response.json()["detail"]
    garbage = client.post("/api/skills", content=body, headers={"content-length": "12abc"})
    assert garbage.status_code == 400 and "'12abc'" in garbage.json()["detail"]
    assert ok(client.get("/api/skills")) == []


def test_a_chunked_body_over_the_limit_is_413_and_stores_nothing(tmp_path) -> None:
    settings = Settings(
        **{**BASE, "db": tmp_path / "s.db", "simulate": False, "port": 0, "max_body_bytes": LIMIT}
    )
    sent = []

    def chunks() -> Iterator[bytes]:
        body = skill_body(10 * LIMIT)
        for start in range(0, len(body), 1024):
            sent.append(start)
            yield body[start : start + 1024]

    with serve_in_thread(settings) as (_, url), httpx.Client(base_url=url, timeout=30) as client:
        response = client.post("/api/skills", content=chunks(), headers={"content-type": "application/json"})
        assert "content-length" not in response.request.headers  # it went chunked
        assert response.status_code == 413
        assert response.json() == {"detail": f"the request body is larger than the limit of {LIMIT} bytes"}
        assert client.get("/api/skills").json() == []
        small = client.post(
            "/api/skills", content=iter([skill_body(10)]), headers={"content-type": "application/json"}
        )
        assert small.status_code == 201


def test_uploads_have_their_own_limit(make_client: MakeClient) -> None:
    client = make_client(simulate=False, max_body_bytes=LIMIT, max_upload_bytes=4 * LIMIT)
    csv = "t,x,y\n" + "".join(f"{i / 100},{i},{i}\n" for i in range(400))
    assert LIMIT < len(csv) < 4 * LIMIT
    skill = ok(
        client.post("/api/skills", content=skill_body(0), headers={"content-type": "application/json"}), 201
    )
    files = {"file": ("big.csv", csv.encode(), "text/csv")}
    response = client.post(f"/api/skills/{skill['id']}/demonstrations/upload", files=files)
    assert response.status_code == 201, response.text
