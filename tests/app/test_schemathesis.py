"""schemathesis against /openapi.json of a running `vmp-studio serve`: no request gets a 5xx, and
every response matches the schema the document declares for its status (422s included: request
validation errors and the engine's refusals have one documented shape each)."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

from tests.support.server import start_server


def test_no_operation_answers_with_a_server_error(tmp_path):
    server = start_server(tmp_path / "s.db", "--no-train-examples")
    try:
        command = [
            str(Path(sys.executable).parent / "schemathesis"),
            "run",
            f"{server.url}/openapi.json",
            "--checks",
            "not_a_server_error,response_schema_conformance",
            "--max-examples",
            "20",
            "--phases",
            "examples,fuzzing",
            "--seed",
            "1",
            "--request-timeout",
            "60",
            # Starting experiments or an improvement runs minutes of CPU per request; they have
            # their own tests.
            "--exclude-path-regex",
            "^/api/experiments/|/improve$",
        ]
        result = subprocess.run(command, capture_output=True, text=True, timeout=600, cwd=tmp_path)
        assert result.returncode == 0, result.stdout[-4000:] + result.stderr[-2000:]
    finally:
        server.stop()
