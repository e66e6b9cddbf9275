"""A real Ray head for tests: ``ray start --head --block`` on loopback, stopped by its own process id.

Ray maps 127.0.0.1 to the machine's network address unless ``RAY_ENABLE_WINDOWS_OR_OSX_CLUSTER``
is 0 (its loopback mode), both in the head and in the driver, which reads it when ``ray`` is
first imported; and a head turns token authentication on when ``~/.ray/auth_token`` exists (a
local ``ray.init`` writes one), which the driver then lacks. :data:`HEAD_ENV` fixes both, for
the head and, set by ``tests/conftest.py`` before any test runs, for the tests' process.
"""

from __future__ import annotations

import os
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
from collections.abc import Iterator
from contextlib import closing, contextmanager
from pathlib import Path

from tests.support.waiting import wait_for

#: Ray's switches: nodes on 127.0.0.1, no token authentication (nothing but loopback reaches it).
HEAD_ENV = {"RAY_ENABLE_WINDOWS_OR_OSX_CLUSTER": "0", "RAY_AUTH_MODE": "disabled"}


def free_port() -> int:
    """A TCP port on loopback nobody listens on (now)."""
    with closing(socket.socket()) as probe:
        probe.bind(("127.0.0.1", 0))
        return int(probe.getsockname()[1])


def _answers(port: int) -> bool:
    try:
        socket.create_connection(("127.0.0.1", port), 0.2).close()
    except OSError:
        return False
    return True


@contextmanager
def ray_head(num_cpus: int = 2) -> Iterator[str]:
    """Start a Ray head with ``num_cpus`` CPUs on free loopback ports; yield its address.

    Its temporary folder (sessions, logs, sockets) is a fresh short one under the system's
    (Ray's socket paths must stay under 108 characters) and goes when the head stops.
    """
    port = free_port()
    temp = Path(tempfile.mkdtemp(prefix="ray"))
    command = [
        str(Path(sys.executable).with_name("ray")),
        "start",
        "--head",
        "--block",
        f"--port={port}",
        "--node-ip-address=127.0.0.1",
        f"--num-cpus={num_cpus}",
        "--include-dashboard=false",
        f"--dashboard-port={free_port()}",
        f"--dashboard-agent-listen-port={free_port()}",
        "--object-store-memory=200000000",
        "--disable-usage-stats",
        f"--temp-dir={temp}",
    ]
    env = {**os.environ, **HEAD_ENV}
    with open(temp / "head.log", "w") as log:
        head = subprocess.Popen(
            command, stdout=log, stderr=subprocess.STDOUT, env=env, start_new_session=True
        )
    try:
        wait_for(
            lambda: head.poll() is not None or _answers(port),
            timeout=120,
            message=lambda: f"the Ray head did not answer:\n{(temp / 'head.log').read_text()}",
        )
        assert head.poll() is None, f"the Ray head exited:\n{(temp / 'head.log').read_text()}"
        yield f"127.0.0.1:{port}"
    finally:
        head.terminate()  # --block: the head stops the processes it started
        try:
            head.wait(60)
        except subprocess.TimeoutExpired:
            os.killpg(head.pid, signal.SIGKILL)  # its own session: only what it started
            head.wait()
        shutil.rmtree(temp, ignore_errors=True)
