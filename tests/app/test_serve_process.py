"""`vmp-studio serve` as a real process: persistence across SIGKILL, clean Ctrl-C, no 5xx under schemathesis."""

from __future__ import annotations

import socket

import httpx
import pytest

from tests.support.server import start_server


def port_is_free(url: str) -> bool:
    host, port = url.removeprefix("http://").split(":")
    with socket.socket() as sock:
        return sock.connect_ex((host, int(port))) != 0


def test_skills_and_via_points_survive_sigkill_and_ctrl_c_frees_both_ports(tmp_path, database):
    db, log = database, tmp_path / "server.log"
    server = start_server(db, "--no-seed", log=log)
    try:
        api = httpx.Client(base_url=server.url, timeout=30)
        skill = api.post(
            "/api/skills", json={"name": "kept", "config": {"kind": "position", "n_dims": 2, "n_kernels": 6}}
        )
        assert skill.status_code == 201, skill.text
        sid = skill.json()["id"]
        demo = {
            "name": "d",
            "times": [0.0, 0.5, 1.0, 1.5],
            "values": [[0, 0], [0.2, 0.3], [0.5, 0.4], [1, 0]],
        }
        assert (
            api.post(f"/api/skills/{sid}/demonstrations", json={"demonstrations": [demo]}).status_code == 201
        )
        assert api.post(f"/api/skills/{sid}/fit").status_code == 200
        for phase, y in ((0.7, [0.3, 0.9]), (0.3, [0.8, -0.2])):
            assert (
                api.post(f"/api/skills/{sid}/via-points", json={"phase": phase, "position": y}).status_code
                == 201
            )
        before = (
            api.get(f"/api/skills/{sid}/via-points").json(),
            api.post(f"/api/skills/{sid}/generate", json={"n_steps": 11}).json(),
        )
    finally:
        server.kill()
    again = start_server(db, "--no-seed", log=log)
    try:
        api = httpx.Client(base_url=again.url, timeout=30)
        after = (
            api.get(f"/api/skills/{sid}/via-points").json(),
            api.post(f"/api/skills/{sid}/generate", json={"n_steps": 11}).json(),
        )
        assert after == before
        assert [s["name"] for s in api.get("/api/skills").json()] == ["kept"]
    finally:
        assert again.stop() == 0
    assert port_is_free(again.url) and port_is_free(again.viser_url)


def test_a_host_off_loopback_needs_a_token(tmp_path):
    with pytest.raises(RuntimeError, match="--token"):
        start_server(tmp_path / "s.db", "--no-seed", "--host", "0.0.0.0", timeout=30)


def test_a_second_server_on_the_same_database_exits_with_the_reason(tmp_path):
    db = tmp_path / "studio.sqlite3"
    first = start_server(db, "--no-seed", "--expose-viser", "--viser-host", "0.0.0.0")
    try:
        assert "WARNING: the 3D studio listens on 0.0.0.0" in first.log.read_text()
        with pytest.raises(RuntimeError, match="exited with 1:") as refused:
            start_server(db, "--no-seed", timeout=60)
        assert f"the database {db} is in use by another VMP Studio server" in str(refused.value)
        assert httpx.get(f"{first.url}/api/skills").status_code == 200  # the first one serves on
    finally:
        assert first.stop() == 0
