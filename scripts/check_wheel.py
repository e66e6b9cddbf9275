"""Build the wheel, install it (not editable) into a fresh venv and check that the studio serves.

Run with the project's environment: ``.venv/bin/python scripts/check_wheel.py``. The fresh venv
gets the wheel alone (``--no-deps``); its dependencies come from the running environment's
site-packages through a ``.pth`` line (not ``--system-site-packages``, which would give the base
interpreter's packages, not this venv's). That environment's own editable install of the project
is not visible there: ``.pth`` files of an added path are not processed. The server runs from
an empty directory, so nothing of the checkout can be imported by accident. Exits non-zero on
the first failed check.
"""

from __future__ import annotations

import os
import shutil
import socket
import sqlite3
import subprocess
import sys
import sysconfig
import tempfile
import time
import venv
from pathlib import Path

import httpx

from app.store import head  # of the checkout: the revision the installed wheel must create

ROOT = Path(__file__).resolve().parent.parent
#: What a wheel is built from (app/scenes and app/static link to the top-level folders).
SOURCES = ("pyproject.toml", "README.md", "vmp", "app", "scenes", "static")


def free_port() -> int:
    """A TCP port that was free a moment ago on loopback."""
    with socket.socket() as sock:
        sock.bind(("127.0.0.1", 0))
        return int(sock.getsockname()[1])


def build_wheel(out: Path) -> Path:
    """The project's wheel, built into ``out`` from a copy of the sources.

    The copy keeps the checkout free of build/ and egg-info, and a stale build/ from going into
    the wheel. Needs setuptools in this environment (a dev dependency): no download.
    """
    tree = out / "src"
    tree.mkdir()
    for name in SOURCES:
        if (ROOT / name).is_dir():
            ignore = shutil.ignore_patterns("__pycache__", "*.egg-info")
            shutil.copytree(ROOT / name, tree / name, symlinks=True, ignore=ignore)
        else:
            shutil.copy2(ROOT / name, tree / name)
    command = [sys.executable, "-m", "pip", "wheel", str(tree), "--no-deps", "--no-build-isolation", "-q"]
    subprocess.run([*command, "-w", str(out)], check=True, capture_output=True, timeout=600)
    (wheel,) = out.glob("vmp_studio-*.whl")
    return wheel


def install(wheel: Path, env_dir: Path) -> Path:
    """A fresh venv holding ``wheel``, with this environment's packages behind it; its bin dir."""
    venv.create(env_dir, with_pip=True)
    python = env_dir / "bin" / "python"
    purelib = subprocess.run(
        [str(python), "-c", "import sysconfig; print(sysconfig.get_paths()['purelib'])"],
        check=True,
        capture_output=True,
        text=True,
    ).stdout.strip()
    (Path(purelib) / "dependencies.pth").write_text(sysconfig.get_paths()["purelib"] + "\n")
    subprocess.run([str(python), "-m", "pip", "install", "--no-deps", "-q", str(wheel)], check=True)
    return env_dir / "bin"


def revision(db: Path) -> str | None:
    """The Alembic revision an SQLite file is at (None: none)."""
    with sqlite3.connect(db) as connection:
        row = connection.execute("SELECT version_num FROM alembic_version").fetchone()
    connection.close()
    return None if row is None else str(row[0])


def check_serves(bin_dir: Path, work: Path) -> None:
    """Starts ``vmp-studio serve`` from ``work`` and checks /, /api/skills and /api/sim."""
    where = subprocess.run(
        [str(bin_dir / "python"), "-c", "import app, app.resources as r; print(app.__file__, r.SCENES)"],
        check=True,
        capture_output=True,
        text=True,
        cwd=work,
    ).stdout
    if str(ROOT) in where:
        raise SystemExit(f"the installed studio imports from the checkout: {where}")
    port = free_port()
    command = [str(bin_dir / "vmp-studio"), "serve", "--port", str(port), "--viser-port", str(free_port())]
    command += ["--db", str(work / "studio.sqlite3"), "--no-train-examples"]
    log = (work / "serve.log").open("wb")
    server = subprocess.Popen(command, cwd=work, stdout=log, stderr=subprocess.STDOUT, env=dict(os.environ))
    url = f"http://127.0.0.1:{port}"
    try:
        deadline = time.monotonic() + 180
        while True:
            if server.poll() is not None or time.monotonic() > deadline:
                raise SystemExit(f"the server did not start:\n{(work / 'serve.log').read_text()[-3000:]}")
            try:
                if httpx.get(f"{url}/api/health", timeout=1).status_code == 200:
                    break
            except httpx.HTTPError:
                time.sleep(0.5)
        page = httpx.get(f"{url}/", timeout=30)
        skills = httpx.get(f"{url}/api/skills", timeout=30)
        sim = httpx.get(f"{url}/api/sim", timeout=30)
        docs = httpx.get(f"{url}/docs", timeout=30)
        swagger = httpx.get(f"{url}/docs-assets/swagger-ui-bundle.js", timeout=30)
        checks = {
            "GET / is the landing page": page.status_code == 200 and "<html" in page.text.lower(),
            "GET /api/skills lists the seeded skills": skills.status_code == 200 and len(skills.json()) > 0,
            "GET /api/sim shows a scene": sim.status_code == 200 and bool(sim.json().get("scene")),
            "GET /docs loads Swagger UI from this server": docs.status_code == 200
            and "/docs-assets/swagger-ui-bundle.js" in docs.text
            and swagger.status_code == 200,
            "the store is at the newest schema revision (the migrations ship)": revision(
                work / "studio.sqlite3"
            )
            == head(),
        }
        for what, passed in checks.items():
            print(f"{'ok  ' if passed else 'FAIL'} {what}")
        if not all(checks.values()):
            raise SystemExit(
                f"the installed wheel does not serve:\n{(work / 'serve.log').read_text()[-3000:]}"
            )
    finally:
        server.terminate()
        server.wait(timeout=60)
        log.close()


def main() -> None:
    """Build, install, serve, check."""
    with tempfile.TemporaryDirectory(prefix="vmp-wheel-") as temp:
        temp_dir = Path(temp)
        wheel = build_wheel(temp_dir)
        print(f"built {wheel.name}")
        bin_dir = install(wheel, temp_dir / "venv")
        work = temp_dir / "work"
        work.mkdir()
        check_serves(bin_dir, work)


if __name__ == "__main__":
    main()
