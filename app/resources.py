"""Folders shipped inside the package: the MuJoCo scenes and the landing page.

They are package data of ``app`` (``app/scenes`` and ``app/static``; in the repository these are
links to the top-level ``scenes/`` and ``static/``), found through :mod:`importlib.resources`, so
an installed wheel finds them as well as a source checkout or an editable install.
"""

from __future__ import annotations

from importlib.resources import files
from pathlib import Path


def package_folder(name: str) -> Path:
    """The folder ``name`` shipped in the ``app`` package, as a real path.

    Raises:
        FileNotFoundError: If the installation lacks the folder.
    """
    folder = Path(str(files("app") / name)).resolve()  # pip installs packages unzipped: a real folder
    if not folder.is_dir():
        raise FileNotFoundError(
            f"the installation of the studio lacks its {name!r} folder (looked in {folder})"
        )
    return folder


#: The MJCF scenes, one folder per robot (``scenes/<robot>/scene_<task>.xml``).
SCENES = package_folder("scenes")
#: The landing page and its assets, served at / and /static.
STATIC = package_folder("static")
