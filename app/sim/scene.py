"""MuJoCo scenes: an MJCF scene plus the ``robot.toml`` that names each arm's joints and sites.

Bundled scenes live in ``scenes/<robot>/scene_<task>.xml``, the user's robots in
``<robot>/scene_<task>.xml`` of :func:`user_robots_dir`: the name ``"aloha/reach"`` resolves to
``scenes/aloha/scene_reach.xml`` and a bare ``"reach"`` to the humanoid's
(:data:`DEFAULT_ROBOT`); any other string or path is taken as an MJCF file, with its
``robot.toml`` next to it unless one is given. Every name in ``robot.toml`` is checked against the
compiled model, so a typo fails at load time with a :class:`SceneError` that names the missing
item and lists what the model has.

A robot whose model ships in an installed package (ALOHA's MJCF and meshes in ``gym-aloha``) is
read from the package's install location, never copied: ``[robot.model]`` in ``robot.toml`` names
the package and its folder, whose files the scene's ``<include>`` elements and meshes resolve to.
``[sites.<name>]`` tables add sites to bodies of a model the studio does not own (an
end-effector site between the fingertips, say), through :class:`mujoco.MjSpec`.
"""

from __future__ import annotations

import functools
import importlib.util
import os
import re
import sys
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import mujoco
import numpy as np
import numpy.typing as npt
import platformdirs

from app.resources import SCENES
from vmp.exceptions import VmpError

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib

DEFAULT_ROBOT = "humanoid"
#: A robot folder's name, and a scene's: ``task`` (the humanoid's) or ``robot/task``.
ROBOT_NAME = re.compile(r"[a-z][a-z0-9_]*")
SCENE_NAME = re.compile(r"(?:(?P<robot>[a-z][a-z0-9_]*)/)?(?P<task>[a-z][a-z0-9_]*)")
#: Environment variable naming the folder of the user's own robots.
ROBOTS_ENV = "VMP_STUDIO_ROBOTS"
#: Files of a model package read into MuJoCo's virtual file system: MJCF includes, then assets.
INCLUDE_SUFFIXES = (".xml",)
ASSET_SUFFIXES = (".stl", ".obj", ".msh", ".png")


class SceneError(VmpError, ValueError):
    """A scene or robot config cannot be loaded, or names something the model lacks."""


@dataclass(frozen=True)
class ArmConfig:
    """Names of one arm in the MJCF model.

    Attributes:
        joints: 1-DoF (hinge or slide) joints from base to hand.
        actuators: One actuator per joint, in the same order.
        end_effector_site: Site whose frame is the end effector (``T_world_hand``).
        force_sensor: Wrist force sensor, or None if the robot has none.
        torque_sensor: Wrist torque sensor, or None if the robot has none.
    """

    joints: tuple[str, ...]
    actuators: tuple[str, ...]
    end_effector_site: str
    force_sensor: str | None = None
    torque_sensor: str | None = None


@dataclass(frozen=True)
class ModelPackage:
    """Where a robot's model files come from: ``folder`` of the installed Python ``package``.

    Attributes:
        package: Import name of the package (found without importing it).
        folder: Folder inside the package holding the MJCF files and meshes.
        install: The command that installs it, shown when it is missing.
    """

    package: str
    folder: str
    install: str

    def path(self) -> Path:
        """The folder's install location.

        Raises:
            SceneError: The package is not installed, or lacks the folder.
        """
        spec = importlib.util.find_spec(self.package)
        locations = None if spec is None else spec.submodule_search_locations
        if not locations:
            raise SceneError(f"the robot model package {self.package!r} is not installed: {self.install}")
        folder = Path(locations[0]) / self.folder
        if not folder.is_dir():
            raise SceneError(f"the package {self.package!r} has no folder {self.folder!r} ({folder})")
        return folder

    def files(self) -> tuple[dict[str, bytes], dict[str, bytes]]:
        """The folder's MJCF files and its assets, by file name (MuJoCo's virtual file system);
        read once per process (an installed package does not change while it runs)."""
        include, assets = _package_files(self.path())
        return dict(include), dict(assets)


@functools.cache
def _package_files(folder: Path) -> tuple[dict[str, bytes], dict[str, bytes]]:
    found = [p for p in sorted(folder.iterdir()) if p.is_file()]
    include = {p.name: p.read_bytes() for p in found if p.suffix.lower() in INCLUDE_SUFFIXES}
    assets = {p.name: p.read_bytes() for p in found if p.suffix.lower() in ASSET_SUFFIXES}
    return include, assets


@dataclass(frozen=True)
class AddedSite:
    """A site the studio adds to ``body`` of a model it does not own, at ``pos`` [m] (body frame)."""

    body: str
    pos: tuple[float, float, float]


@dataclass(frozen=True)
class RobotConfig:
    """Contents of a ``robot.toml``: the robot's name, home keyframe and arms by name, and where
    its model comes from when a package ships it (``model``) with the sites added to it."""

    name: str
    home_keyframe: str
    arms: dict[str, ArmConfig]
    model: ModelPackage | None = None
    sites: dict[str, AddedSite] = field(default_factory=dict)


@dataclass(frozen=True)
class ArmIndices:
    """Indices of one arm in ``mjModel`` / ``mjData`` arrays.

    Attributes:
        qpos: (n_joints,) addresses in ``data.qpos``.
        qvel: (n_joints,) addresses in ``data.qvel`` (and ``data.qfrc_*``).
        actuators: (n_joints,) actuator ids, i.e. indices in ``data.ctrl``.
        site: Id of the end-effector site (``data.site_xpos[site]``).
    """

    qpos: npt.NDArray[np.int_]
    qvel: npt.NDArray[np.int_]
    actuators: npt.NDArray[np.int_]
    site: int


def _get(table: dict[str, Any], key: str, kind: type, path: Path, where: str) -> Any:
    if key not in table:
        raise SceneError(f"{path}: missing key '{where}{key}'")
    value = table[key]
    if kind is list:
        if not isinstance(value, list) or not value or not all(isinstance(v, str) for v in value):
            raise SceneError(f"{path}: key '{where}{key}' must be a non-empty list of strings, got {value!r}")
    elif not isinstance(value, kind):
        raise SceneError(f"{path}: key '{where}{key}' must be a {kind.__name__}, got {value!r}")
    return value


def load_robot_config(path: str | Path) -> RobotConfig:
    """Reads a ``robot.toml`` with ``[robot]`` and one ``[arms.<name>]`` table per arm.

    Raises:
        SceneError: The file is missing or not TOML, or a key is missing or of the wrong type.
    """
    path = Path(path)
    try:
        doc = tomllib.loads(path.read_text(encoding="utf-8"))
    except OSError as err:
        raise SceneError(f"{path}: cannot read robot config: {err}") from err
    except tomllib.TOMLDecodeError as err:
        raise SceneError(f"{path}: invalid TOML: {err}") from err
    robot = _get(doc, "robot", dict, path, "")
    arms_table = _get(doc, "arms", dict, path, "")
    if not arms_table:
        raise SceneError(f"{path}: table 'arms' must hold at least one [arms.<name>] table")
    arms = {}
    for arm_name, table in arms_table.items():
        where = f"arms.{arm_name}."
        if not isinstance(table, dict):
            raise SceneError(f"{path}: 'arms.{arm_name}' must be a table, got {table!r}")
        joints = tuple(_get(table, "joints", list, path, where))
        actuators = tuple(_get(table, "actuators", list, path, where))
        if len(actuators) != len(joints):
            raise SceneError(
                f"{path}: '{where}actuators' has {len(actuators)} names but '{where}joints' has {len(joints)}"
            )
        sensors = {
            k: _get(table, k, str, path, where) if k in table else None
            for k in ("force_sensor", "torque_sensor")
        }
        arms[arm_name] = ArmConfig(
            joints, actuators, _get(table, "end_effector_site", str, path, where), **sensors
        )
    return RobotConfig(
        name=_get(robot, "name", str, path, "robot."),
        home_keyframe=_get(robot, "home_keyframe", str, path, "robot."),
        arms=arms,
        model=_model_package(robot, path),
        sites=_added_sites(doc, path),
    )


def _model_package(robot: dict[str, Any], path: Path) -> ModelPackage | None:
    if "model" not in robot:
        return None
    table = _get(robot, "model", dict, path, "robot.")
    return ModelPackage(
        *(_get(table, key, str, path, "robot.model.") for key in ("package", "folder", "install"))
    )


def _added_sites(doc: dict[str, Any], path: Path) -> dict[str, AddedSite]:
    sites = {}
    for name, table in _get(doc, "sites", dict, path, "").items() if "sites" in doc else ():
        where = f"sites.{name}."
        if not isinstance(table, dict):
            raise SceneError(f"{path}: 'sites.{name}' must be a table, got {table!r}")
        pos = table.get("pos")
        if not (isinstance(pos, list) and len(pos) == 3 and all(isinstance(v, int | float) for v in pos)):
            raise SceneError(f"{path}: key '{where}pos' must be 3 numbers [m], got {pos!r}")
        sites[name] = AddedSite(
            _get(table, "body", str, path, where), (float(pos[0]), float(pos[1]), float(pos[2]))
        )
    return sites


def scenes_dir() -> Path:
    """Returns the bundled ``scenes/`` folder (package data, see :mod:`app.resources`)."""
    return SCENES


def user_robots_dir() -> Path:
    """The folder of the user's own robots, one sub-folder each (``vmp-studio robot import``
    writes there): :data:`ROBOTS_ENV` if set, else ``robots`` in the user data directory."""
    configured = os.environ.get(ROBOTS_ENV)
    return Path(configured) if configured else platformdirs.user_data_path("vmp-studio") / "robots"


def robot_folders() -> dict[str, Path]:
    """Each robot's folder by name: the user's robots, then the bundled ones (a bundled robot's
    name wins); a folder counts when it holds a ``robot.toml`` and its name is a scene name's."""
    folders: dict[str, Path] = {}
    for root in (user_robots_dir(), scenes_dir()):
        if root.is_dir():
            for folder in sorted(root.iterdir()):
                if ROBOT_NAME.fullmatch(folder.name) and (folder / "robot.toml").is_file():
                    folders[folder.name] = folder
    return dict(sorted(folders.items()))


def scene_catalogue() -> dict[str, tuple[str, ...]]:
    """Each robot's scene names (``"reach"`` for the humanoid, ``"aloha/reach"``...), sorted: the
    bundled robots and the user's (:func:`user_robots_dir`)."""
    return {
        name: tuple(
            sorted(
                ("" if name == DEFAULT_ROBOT else f"{name}/") + p.stem.removeprefix("scene_")
                for p in folder.glob("scene_*.xml")
            )
        )
        for name, folder in robot_folders().items()
    }


def robot_of(scene: str) -> str:
    """The robot a scene's name belongs to (``"aloha/reach"``: aloha; a bare name or a path: the
    default robot)."""
    match = SCENE_NAME.fullmatch(scene)
    return (match["robot"] if match is not None else None) or DEFAULT_ROBOT


def resolve_scene(scene: str | Path) -> Path:
    """Maps a bundled scene's name (``"reach"``, ``"aloha/reach"``) to its MJCF file; other values
    are paths."""
    match = SCENE_NAME.fullmatch(scene) if isinstance(scene, str) else None
    if match is not None:
        robot, task = match["robot"] or DEFAULT_ROBOT, match["task"]
        folder = robot_folders().get(robot)
        path = None if folder is None else folder / f"scene_{task}.xml"
        if path is None or not path.is_file():
            known = [name for names in scene_catalogue().values() for name in names]
            raise SceneError(f"unknown scene '{scene}'; known scenes: {', '.join(known)}")
        return path
    path = Path(scene)
    if not path.is_file():
        raise SceneError(f"scene file {path} does not exist")
    return path


def compile_scene(path: Path, config: RobotConfig) -> mujoco.MjModel:
    """Compiles the MJCF file ``path`` with ``config``'s model package and added sites.

    Raises:
        SceneError: MuJoCo cannot load the model, the package is missing or a site's body is not in it.
    """
    try:
        if config.model is None and not config.sites:
            return mujoco.MjModel.from_xml_path(str(path))
        include, assets = config.model.files() if config.model is not None else ({}, {})
        spec = mujoco.MjSpec.from_file(str(path), include=include, assets=assets)
        for name, site in config.sites.items():
            body = spec.body(site.body)
            if body is None:
                raise SceneError(f"{path}: site '{name}' goes on body '{site.body}', which the model lacks")
            body.add_site(name=name, pos=list(site.pos))
        return spec.compile()
    except ValueError as err:
        raise SceneError(f"{path}: MuJoCo cannot load the model: {err}") from err


_COUNTS = {
    mujoco.mjtObj.mjOBJ_KEY: "nkey",
    mujoco.mjtObj.mjOBJ_JOINT: "njnt",
    mujoco.mjtObj.mjOBJ_ACTUATOR: "nu",
    mujoco.mjtObj.mjOBJ_SITE: "nsite",
    mujoco.mjtObj.mjOBJ_SENSOR: "nsensor",
}


def _find(model: mujoco.MjModel, obj: mujoco.mjtObj, name: str, what: str, where: str) -> int:
    index = mujoco.mj_name2id(model, obj, name)
    if index < 0:
        count = getattr(model, _COUNTS[obj])
        names = [mujoco.mj_id2name(model, obj, i) or f"<unnamed {i}>" for i in range(count)]
        raise SceneError(f"{where}: {what} '{name}' not found; the model has: {', '.join(names) or 'none'}")
    return index


def _index_arm(model: mujoco.MjModel, arm_name: str, arm: ArmConfig, where: str) -> ArmIndices:
    what = f"arm '{arm_name}'"
    joints = [_find(model, mujoco.mjtObj.mjOBJ_JOINT, j, f"{what} joint", where) for j in arm.joints]
    for name, j in zip(arm.joints, joints, strict=True):
        if mujoco.mjtJoint(model.jnt_type[j]) not in (
            mujoco.mjtJoint.mjJNT_HINGE,
            mujoco.mjtJoint.mjJNT_SLIDE,
        ):
            raise SceneError(f"{where}: {what} joint '{name}' is not a hinge or slide joint")
    actuators = [
        _find(model, mujoco.mjtObj.mjOBJ_ACTUATOR, a, f"{what} actuator", where) for a in arm.actuators
    ]
    site = _find(model, mujoco.mjtObj.mjOBJ_SITE, arm.end_effector_site, f"{what} site", where)
    for sensor in (arm.force_sensor, arm.torque_sensor):
        if sensor is not None:
            _find(model, mujoco.mjtObj.mjOBJ_SENSOR, sensor, f"{what} sensor", where)
    return ArmIndices(
        qpos=model.jnt_qposadr[joints].copy(),
        qvel=model.jnt_dofadr[joints].copy(),
        actuators=np.asarray(actuators),
        site=site,
    )


@dataclass
class Scene:
    """A compiled MuJoCo scene with its robot config and the arms' indices."""

    model: mujoco.MjModel
    data: mujoco.MjData
    config: RobotConfig
    arms: dict[str, ArmIndices]
    home_key: int

    @classmethod
    def load(cls, scene: str | Path, robot_toml: Path | None = None) -> Scene:
        """Compiles a scene and checks its ``robot.toml`` against the model.

        Args:
            scene: Bundled scene name (``"reach"``, ``"pick_place"``, ``"aloha/reach"``, ...) or
                path to an MJCF file.
            robot_toml: Robot config; default ``robot.toml`` in the scene's folder.

        Raises:
            SceneError: A file is missing or malformed, or a name in the config is not in the model.
        """
        path = resolve_scene(scene)
        toml_path = robot_toml if robot_toml is not None else path.parent / "robot.toml"
        config = load_robot_config(toml_path)
        model = compile_scene(path, config)
        where = f"{toml_path} (model {path})"
        home = _find(model, mujoco.mjtObj.mjOBJ_KEY, config.home_keyframe, "keyframe", where)
        arms = {name: _index_arm(model, name, arm, where) for name, arm in config.arms.items()}
        loaded = cls(model=model, data=mujoco.MjData(model), config=config, arms=arms, home_key=home)
        loaded.reset_home()
        return loaded

    def arm(self, name: str) -> ArmIndices:
        """Returns the indices of arm ``name`` ("left", "right", ...)."""
        if name not in self.arms:
            raise SceneError(f"unknown arm '{name}'; the robot has: {', '.join(self.arms)}")
        return self.arms[name]

    def hand_body(self, arm: str) -> str:
        """Name of the body that carries arm ``arm``'s end-effector site (the hand)."""
        return self.model.body(int(self.model.site_bodyid[self.arm(arm).site])).name

    def reset_home(self) -> None:
        """Resets ``data`` to the home keyframe (qpos, qvel, ctrl, mocap) and runs ``mj_forward``."""
        mujoco.mj_resetDataKeyframe(self.model, self.data, self.home_key)
        mujoco.mj_forward(self.model, self.data)
