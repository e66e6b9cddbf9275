"""The wheel built from the project holds what an installed studio needs: scenes and landing page."""

from __future__ import annotations

import runpy
import zipfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
#: The CI script's builder (scripts/ is not a package): one way of building, for both.
build_wheel = runpy.run_path(str(ROOT / "scripts" / "check_wheel.py"))["build_wheel"]


def test_the_wheel_ships_every_scene_and_static_file(tmp_path: Path) -> None:
    with zipfile.ZipFile(build_wheel(tmp_path)) as wheel:
        names = set(wheel.namelist())
        for folder in ("scenes", "static"):
            shipped = {
                path.relative_to(ROOT).as_posix() for path in (ROOT / folder).rglob("*") if path.is_file()
            }
            assert shipped, folder
            assert {f"app/{name}" for name in shipped} <= names
            for name in shipped:  # the files themselves, not links to a checkout
                assert wheel.read(f"app/{name}") == (ROOT / name).read_bytes()
        assert "app/data/examples.npz" in names and "vmp/py.typed" in names
        assert not any(name.startswith(("tests/", "scenes/", "static/")) for name in names)
