"""The robots the studio has scenes for, and whether each can load here.

A robot is a folder with a ``robot.toml`` and its ``scene_<task>.xml`` files: bundled in
``scenes/<robot>/``, or the user's own (imported from a URDF) in :func:`~app.sim.scene.user_robots_dir`.
One whose model ships in a package (ALOHA in ``gym-aloha``) loads only where that package is
installed: :func:`robots` says which, and how to install the others.
"""

from __future__ import annotations

from dataclasses import dataclass

from app.sim.scene import SceneError, load_robot_config, robot_folders, scene_catalogue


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
    folders = robot_folders()
    for name, scenes in scene_catalogue().items():
        config = load_robot_config(folders[name] / "robot.toml")
        missing = None
        if config.model is not None:
            try:
                config.model.path()
            except SceneError as error:
                missing = str(error)
        entries.append(RobotEntry(name, scenes, tuple(config.arms), missing))
    return entries
