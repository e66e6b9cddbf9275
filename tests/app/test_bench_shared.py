"""The shared-studio benchmark's measurement: two studio processes on one PostgreSQL lose no write."""

from __future__ import annotations

from pathlib import Path

from app.bench.cluster import INSTALL_HINT, Cluster, binaries
from app.bench.shared import measure


def test_two_processes_under_mixed_load_lose_no_write_and_serve_alike(postgres: Cluster) -> None:
    figures = measure(postgres.create(), processes=2, threads=4, requests=8)
    # 4 clients x 8 requests, every 4th a via-point change on a skill two clients write
    assert figures["writes acknowledged"] + figures["writes refused (409)"] == 8
    assert figures["writes acknowledged"] > 0
    assert figures["lost writes"] == 0 and figures["stale skills"] == 0
    assert 0 < figures["p50 ms"] <= figures["p99 ms"]


def test_without_server_binaries_none_are_found_and_the_hint_says_how_to_install(tmp_path: Path) -> None:
    (tmp_path / "15" / "bin").mkdir(parents=True)  # a client-only install: no initdb
    assert binaries(tmp_path) is None
    assert "apt-get install -y postgresql" in INSTALL_HINT
