"""The robots the studio has scenes for, and whether each can load here.

A robot is a folder ``scenes/<robot>/`` with a ``robot.toml`` and its ``scene_<task>.xml`` files.
One whose model ships in a package (ALOHA in ``gym-aloha``) loads only where that package is
installed: :func:`robots` says which, and how to install the others.
"""

from __future__ import annotations

from dataclasses import dataclass

from app.sim.scene import SceneError, bundled_scenes, load_robot_config, scenes_dir


@dataclass(frozen=True)
class RobotEntry:
    """One robot of the catalogue.

    Attributes:
        name: Folder name (the prefix of its scenes' names, none for the default humanoid).
        scenes: Its scenes' names, e.g. ("aloha/bimanual", "aloha/reach").
        arms: Its arms' names, e.g. ("left", "right").
        missing: Why it cannot load here (its model package is not installed, with the install
            command), or None when it can.
    """

    name: str
    scenes: tuple[str, ...]
    arms: tuple[str, ...]
    missing: str | None


def robots() -> list[RobotEntry]:
    """Every bundled robot, by name."""
    entries = []
    for name, scenes in bundled_scenes().items():
        config = load_robot_config(scenes_dir() / name / "robot.toml")
        missing = None
        if config.model is not None:
            try:
                config.model.path()
            except SceneError as error:
                missing = str(error)
        entries.append(RobotEntry(name, scenes, tuple(config.arms), missing))
    return entries
