"""Start `vmp-studio serve` as a real subprocess on free loopback ports, on an SQLite file or a PostgreSQL URL."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from dataclasses import dataclass
from pathlib import Path

import httpx

from app.main import free_port


@dataclass
class ServerProcess:
    """A running server: its process, REST base URL and 3D studio URL."""

    process: subprocess.Popen[bytes]
    url: str
    viser_url: str
    log: Path

    def kill(self) -> None:
        """SIGKILL: no shutdown code runs (what a crash or a power cut does)."""
        self.process.send_signal(signal.SIGKILL)
        self.process.wait(timeout=30)

    def stop(self, timeout: float = 30.0) -> int:
        """SIGINT (Ctrl-C) and wait; returns the exit code."""
        if self.process.poll() is None:
            self.process.send_signal(signal.SIGINT)
            try:
                self.process.wait(timeout=timeout)
            except subprocess.TimeoutExpired:
                self.process.kill()
                self.process.wait()
        return int(self.process.returncode)


def start_server(
    db: str | Path, *args: str, log: Path | None = None, timeout: float = 120.0
) -> ServerProcess:
    """Start the server and wait until /api/health answers (the lifespan has run).

    Args:
        db: The ``--db`` value.
        log: Where the server's output goes (default: beside an SQLite file, ``<db>.log``).
    """
    port, viser_port = free_port(), free_port()
    if log is None:
        if not isinstance(db, Path):
            raise ValueError(f"give a log file for the server on {db}")
        log = db.with_suffix(".log")
    command = [sys.executable, "-m", "app.cli", "serve", "--port", str(port), "--viser-port", str(viser_port)]
    command += ["--db", str(db), *args]
    env = {**os.environ, "PYTHONUNBUFFERED": "1"}
    with log.open("ab") as out:
        process = subprocess.Popen(command, stdout=out, stderr=subprocess.STDOUT, env=env)
    server = ServerProcess(process, f"http://127.0.0.1:{port}", f"http://127.0.0.1:{viser_port}", log)
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if process.poll() is not None:
            raise RuntimeError(f"the server exited with {process.returncode}:\n{log.read_text()[-3000:]}")
        try:
            if httpx.get(f"{server.url}/api/health", timeout=1.0).status_code == 200:
                return server
        except httpx.HTTPError:
            pass
        time.sleep(0.2)
    server.stop()
    raise RuntimeError(f"the server did not answer within {timeout} s:\n{log.read_text()[-3000:]}")
