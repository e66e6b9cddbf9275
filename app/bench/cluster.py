"""A throwaway PostgreSQL cluster for the shared-studio benchmark and the tests: initdb in a temporary
folder, a server on a Unix socket there.

The binaries are Debian's (``apt-get install -y postgresql``, under /usr/lib/postgresql/*/bin).
PostgreSQL refuses to run as root: as root, the cluster belongs to the ``postgres`` user and its
programs run through ``runuser``. The server is tuned for tests (no fsync), never for data.
"""

from __future__ import annotations

import itertools
import os
import shutil
import subprocess
import tempfile
import threading
from pathlib import Path

import psycopg

INSTALL_HINT = "no PostgreSQL server binaries (initdb, postgres) found: install them with `apt-get install -y postgresql`"


def binaries(root: Path = Path("/usr/lib/postgresql")) -> Path | None:
    """The newest ``<root>/<version>/bin`` holding initdb (Debian's layout), or None."""
    found = [path for path in root.glob("*/bin") if (path / "initdb").exists() and path.parent.name.isdigit()]
    return max(found, key=lambda path: int(path.parent.name), default=None) if found else None


class Cluster:
    """A started cluster; :meth:`create` makes empty databases, :meth:`drop` removes one, :meth:`stop`
    everything.

    Args:
        bin_dir: Where initdb, pg_ctl and postgres are.
    """

    def __init__(self, bin_dir: Path) -> None:
        self._bin = bin_dir
        self._root = os.geteuid() == 0
        self.directory = Path(tempfile.mkdtemp(prefix="vmp-pg-"))
        self._data = self.directory / "data"
        if self._root:
            shutil.chown(self.directory, "postgres", "postgres")
        self._names = itertools.count()
        self._lock = threading.Lock()
        self._run(
            "initdb", "-D", str(self._data), "-U", "postgres", "--auth=trust", "-E", "UTF8", "--no-sync"
        )
        options = f"-k {self.directory} -c listen_addresses='' -c fsync=off -c synchronous_commit=off"
        options += " -c full_page_writes=off -c max_connections=200"
        self._run(
            "pg_ctl", "-D", str(self._data), "-o", options, "-l", str(self.directory / "log"), "-w", "start"
        )

    def _run(self, program: str, *args: str) -> None:
        command = [str(self._bin / program), *args]
        if self._root:
            command = ["runuser", "-u", "postgres", "--", *command]
        subprocess.run(command, check=True, capture_output=True)

    def url(self, database: str = "postgres") -> str:
        """The URL of ``database`` on this cluster (over its socket, as the superuser)."""
        return f"postgresql://postgres@/{database}?host={self.directory}"

    def create(self) -> str:
        """A new empty database; returns its URL."""
        with self._lock:
            name = f"test_{next(self._names)}"
        with psycopg.connect(self.url(), autocommit=True) as conn:
            conn.execute(f'CREATE DATABASE "{name}"')
        return self.url(name)

    def drop(self, url: str) -> None:
        """Removes a database made by :meth:`create`, closing any connection left to it."""
        name = url.split("/")[-1].split("?")[0]
        with psycopg.connect(self.url(), autocommit=True) as conn:
            conn.execute(f'DROP DATABASE IF EXISTS "{name}" WITH (FORCE)')

    def stop(self) -> None:
        """Stops the server and removes the cluster's folder."""
        try:
            self._run("pg_ctl", "-D", str(self._data), "-m", "immediate", "-w", "stop")
        finally:
            shutil.rmtree(self.directory, ignore_errors=True)
