"""The landing page, the favicon, health, the studio info, the OpenAPI document and the token."""

from __future__ import annotations

from fastapi.testclient import TestClient

from tests.app.api.conftest import MakeClient, create_skill, ok

ROUTES = {
    ("get", "/api/health"),
    ("get", "/api/studio"),
    ("get", "/api/skills"),
    ("post", "/api/skills"),
    ("get", "/api/skills/{skill_id}"),
    ("patch", "/api/skills/{skill_id}"),
    ("delete", "/api/skills/{skill_id}"),
    ("post", "/api/skills/{skill_id}/fit"),
    ("post", "/api/skills/{skill_id}/duplicate"),
    ("get", "/api/skills/{skill_id}/trajectory"),
    ("get", "/api/skills/{skill_id}/export"),
    ("get", "/api/skills/{skill_id}/executions"),
    ("post", "/api/skills/{skill_id}/generate"),
    ("get", "/api/skills/{skill_id}/demonstrations"),
    ("post", "/api/skills/{skill_id}/demonstrations"),
    ("post", "/api/skills/{skill_id}/demonstrations/upload"),
    ("get", "/api/skills/{skill_id}/demonstrations/{demo_id}"),
    ("delete", "/api/skills/{skill_id}/demonstrations/{demo_id}"),
    ("patch", "/api/skills/{skill_id}/demonstrations/{demo_id}"),
    ("get", "/api/skills/{skill_id}/via-points"),
    ("post", "/api/skills/{skill_id}/via-points"),
    ("patch", "/api/skills/{skill_id}/via-points/{via_point_id}"),
    ("delete", "/api/skills/{skill_id}/via-points/{via_point_id}"),
    ("post", "/api/skills/{skill_id}/via-points/undo"),
    ("post", "/api/skills/{skill_id}/via-points/redo"),
    ("post", "/api/skills/{skill_id}/via-points/avoid-obstacles"),
    ("get", "/api/generalizers"),
    ("post", "/api/generalizers"),
    ("get", "/api/generalizers/{generalizer_id}"),
    ("delete", "/api/generalizers/{generalizer_id}"),
    ("post", "/api/generalizers/{generalizer_id}/train"),
    ("post", "/api/generalizers/{generalizer_id}/export"),
    ("post", "/api/generalizers/{generalizer_id}/query"),
    ("post", "/api/generalizers/{generalizer_id}/replay"),
    ("post", "/api/generalizers/{generalizer_id}/ranker"),
    ("post", "/api/generalizers/{generalizer_id}/improve"),
    ("post", "/api/generalizers/{generalizer_id}/improve/stop"),
    ("get", "/api/jobs"),
    ("get", "/api/jobs/{job_id}"),
    ("post", "/api/jobs/{job_id}/cancel"),
    ("get", "/api/sim"),
    ("get", "/api/sim/last-run"),
    ("get", "/api/sim/robots"),
    ("get", "/api/sim/task/{name}/leader"),
    ("post", "/api/sim/scene"),
    *(
        ("post", f"/api/sim/{name}")
        for name in (
            "select",
            "play",
            "pause",
            "stop",
            "resume",
            "reset",
            "seek",
            "speed",
            "correct",
            "accept",
            "teach/start",
            "teach/stop",
            "task/start",
            "task/stop",
            "task/leader",
            "task/push",
            "task/via-point",
        )
    ),
    ("get", "/api/experiments"),
    ("post", "/api/experiments/{name}"),
}


def test_landing_page(client: TestClient) -> None:
    response = client.get("/")
    assert response.status_code == 200 and response.headers["content-type"].startswith("text/html")
    html = response.text
    assert "<title>VMP Studio</title>" in html and 'href="/docs"' in html and 'id="studio-link"' in html
    assert "http://" not in html and "https://" not in html  # nothing from the network: offline
    script = client.get("/static/index.js")
    assert script.status_code == 200
    assert "/api/studio" in script.text and "/api/skills" in script.text and "viser_url" in script.text
    assert client.get("/static/studio.css").status_code == 200
    assert client.get("/favicon.ico").status_code == 204


def test_health_and_studio(client: TestClient) -> None:
    assert ok(client.get("/api/health")) == {"status": "ok"}
    assert ok(client.get("/api/studio")) == {"viser_url": None, "scene": "reach", "version": "0.1.0"}


def test_openapi_lists_every_route_with_tags(client: TestClient) -> None:
    spec = ok(client.get("/openapi.json"))
    listed = {(method, path) for path, item in spec["paths"].items() for method in item}
    assert listed == ROUTES
    for path, item in spec["paths"].items():
        for operation in item.values():
            assert operation["tags"], path
    upload = spec["paths"]["/api/skills/{skill_id}/demonstrations/upload"]["post"]
    assert "multipart/form-data" in upload["requestBody"]["content"]
    assert "HTTPBearer" in spec["components"]["securitySchemes"]
    assert client.get("/docs").status_code == 200


def test_a_token_guards_every_api_route(make_client: MakeClient) -> None:
    client = make_client(simulate=False, token="s3cret")
    assert client.get("/api/skills").status_code == 401
    response = client.get("/api/health", headers={"Authorization": "Bearer wrong"})
    assert response.status_code == 401 and response.json() == {"detail": "invalid token"}
    assert response.headers["www-authenticate"] == "Bearer"
    assert client.get("/api/skills", headers={"Authorization": "Basic czNjcmV0"}).status_code == 401
    assert "Authorization" in client.get("/api/skills").json()["detail"]
    response = client.post("/api/skills", json={"name": "x", "config": {"kind": "position"}})
    assert response.status_code == 401
    assert (
        client.get(
            "/api/skills/1/via-points", headers={"Authorization": "Bearer \u00e9".encode()}
        ).status_code
        == 401
    )

    client.headers["Authorization"] = "Bearer s3cret"
    assert ok(client.get("/api/skills")) == []
    create_skill(client)
    del client.headers["Authorization"]
    for path in ("/", "/favicon.ico", "/static/index.js", "/docs", "/openapi.json"):
        assert client.get(path).status_code in (200, 204), path


def test_no_token_no_check(client: TestClient) -> None:
    assert client.get("/api/skills", headers={"Authorization": "Bearer anything"}).status_code == 200
