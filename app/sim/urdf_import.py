"""A user's URDF robot made into a studio robot: MJCF, ``robot.toml`` and a scene with a table.

:func:`import_urdf` compiles the URDF through MuJoCo's own URDF importer and writes, into a
folder of the user's:

- ``meshes/``: the URDF's meshes, those MuJoCo cannot read (COLLADA ``.dae`` and others)
  converted to STL with trimesh;
- ``robot.xml``: the compiled model as MJCF, with position servos on every hinge and slide joint
  (the URDF has no actuators: each servo is critically damped at :data:`SERVO_HZ` for the joint's
  own inertia at home), gravity compensation of every body (as a position-controlled robot's
  controller does), a ``home`` keyframe and an end-effector site per arm;
- ``robot.toml``: the arms found (:func:`find_arms`: unbranched chains of at least
  :data:`MIN_ARM_JOINTS` joints that are not legs, fingers or a head), named ``left`` / ``right``
  where the link names say so;
- ``scene_table.xml``: the robot on a floor with a table just below and in front of its hands.

The result is checked: :meth:`~app.sim.scene.Scene.load` finds every named joint, site and
actuator, and each arm's hand is driven by the studio's own task-space controller (mink) to a
test target :data:`TEST_REACH` away over the table; :class:`ImportedRobot` reports how close it
got.

``package://PKG/...`` mesh paths resolve to a folder named ``PKG`` among the URDF's parent
folders, or to a folder the caller gives for ``PKG``.
"""

from __future__ import annotations

import math
import re
import shutil
import time
import xml.etree.ElementTree as ET
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path

import mujoco
import numpy as np
import trimesh

from app.sim.controller import TaskSpaceController, site_pose
from app.sim.scene import Scene, SceneError

#: Mesh formats MuJoCo reads itself; the others are converted to STL.
MUJOCO_MESHES = (".stl", ".obj", ".msh")
#: MuJoCo's hinge and slide joint types (the joints an arm moves with).
MOVING = (int(mujoco.mjtJoint.mjJNT_HINGE), int(mujoco.mjtJoint.mjJNT_SLIDE))
#: Fewest hinge or slide joints in a chain that counts as an arm.
MIN_ARM_JOINTS = 4
#: Chains whose joint or link names match this are not arms.
NOT_ARM = re.compile(
    r"leg|foot|ankle|knee|hip|finger|thumb|head|neck|gripper_(?:left|right)_(?:inner|outer)", re.I
)
#: Least distance of the home posture from a joint limit, as a share of the joint's range.
HOME_MARGIN = 0.05
#: Joints of a gripper at the end of a chain (the arm's hand is the body they hang from).
GRIPPER = re.compile(r"finger|gripper|thumb|claw|jaw", re.I)  # also the bodies of a gripper
#: Natural frequency [Hz] of the added position servos (critically damped).
SERVO_HZ = 8.0
#: Height [m] of the table's top below the lowest part of the hands at home.
TABLE_CLEARANCE = 0.12
#: Test target of the reach check: this far [m] from the hand's home position, down and forward.
TEST_REACH = np.array([0.05, 0.0, -0.05])
#: Largest distance [m] from the test target that counts as reached.
REACHED = 0.01
#: Seconds of simulation the reach check runs.
REACH_SECONDS = 2.0


@dataclass(frozen=True)
class FoundArm:
    """One arm of a model: its joints from base to hand and the body its hand site goes on."""

    name: str
    joints: tuple[str, ...]
    tip: str


@dataclass(frozen=True)
class ImportedRobot:
    """What :func:`import_urdf` wrote and measured.

    Attributes:
        folder: The robot's folder (``robot.xml``, ``robot.toml``, ``scene_table.xml``, ``meshes/``).
        scene: The scene file to load (``vmp-studio serve --scene``).
        arms: The arms found.
        converted: Meshes converted to STL (the others were copied).
        reach_errors: Per arm, the distance [m] of the hand from its test target after the check.
        seconds: Wall-clock time of the import and the check [s].
    """

    folder: Path
    scene: Path
    arms: tuple[FoundArm, ...]
    converted: int
    reach_errors: Mapping[str, float]
    seconds: float

    @property
    def unreached(self) -> list[str]:
        """Arms whose hand stayed farther than :data:`REACHED` from the test target."""
        return [arm for arm, error in self.reach_errors.items() if not error <= REACHED]


def folder_name(name: str) -> str:
    """``name`` as a robot folder's name (lower case letters, digits and ``_``, a letter first)."""
    slug = re.sub(r"[^a-z0-9_]+", "_", name.lower()).strip("_") or "robot"
    return slug if slug[0].isalpha() else f"robot_{slug}"


def _resolve_mesh(filename: str, urdf: Path, packages: Mapping[str, Path]) -> Path:
    """The file a URDF mesh ``filename`` names (plain path, ``file://`` or ``package://``)."""
    if filename.startswith("package://"):
        package, _, rest = filename.removeprefix("package://").partition("/")
        roots = [packages[package]] if package in packages else [p for p in urdf.parents if p.name == package]
        for root in roots:
            if (root / rest).is_file():
                return root / rest
        raise SceneError(
            f"{urdf}: mesh {filename!r}: no folder named {package!r} above the URDF holds {rest!r}; "
            f"name it with --package-dir {package}=FOLDER"
        )
    path = Path(filename.removeprefix("file://"))
    path = path if path.is_absolute() else urdf.parent / path
    if not path.is_file():
        raise SceneError(f"{urdf}: mesh file {filename!r} not found (looked at {path})")
    return path


def _write_meshes(root: ET.Element, urdf: Path, folder: Path, packages: Mapping[str, Path]) -> int:
    """Copies or converts every mesh of ``root`` into ``folder`` and points the URDF at them;
    returns the number converted."""
    folder.mkdir(parents=True, exist_ok=True)
    done: dict[Path, str] = {}
    converted = 0
    for mesh in root.iter("mesh"):
        source = _resolve_mesh(mesh.get("filename", ""), urdf, packages)
        if source not in done:
            suffix = source.suffix.lower()
            name = f"{len(done):03d}_{source.stem}{suffix if suffix in MUJOCO_MESHES else '.stl'}"
            if suffix in MUJOCO_MESHES:
                shutil.copyfile(source, folder / name)
            else:
                loaded = trimesh.load(source, force="mesh")
                if not isinstance(loaded, trimesh.Trimesh) or len(loaded.faces) == 0:
                    raise SceneError(f"{urdf}: mesh {source} has no triangles trimesh can read")
                loaded.export(folder / name)
                converted += 1
            done[source] = name
        mesh.set("filename", done[source])
    return converted


def _compile_urdf(
    urdf: Path, folder: Path, packages: Mapping[str, Path]
) -> tuple[mujoco.MjSpec, mujoco.MjModel, int]:
    """The URDF as an :class:`mujoco.MjSpec` with its meshes in ``folder / "meshes"``, the model
    it compiles to, and the number of meshes converted."""
    try:
        tree = ET.parse(urdf)
    except (OSError, ET.ParseError) as error:
        raise SceneError(f"{urdf}: cannot read the URDF: {error}") from error
    root = tree.getroot()
    if root.tag != "robot":
        raise SceneError(f"{urdf}: the root element is <{root.tag}>, not <robot>")
    for extension in [e for e in root if e.tag in ("gazebo", "transmission", "mujoco")]:
        root.remove(extension)
    converted = _write_meshes(root, urdf, folder / "meshes", packages)
    ET.SubElement(
        ET.SubElement(root, "mujoco"),
        "compiler",
        meshdir="meshes",
        strippath="false",
        discardvisual="false",
        fusestatic="false",
        balanceinertia="true",
    )
    copy = folder / "robot.urdf"
    tree.write(copy, encoding="unicode")
    try:
        spec = mujoco.MjSpec.from_file(str(copy))
        model = spec.compile()
    except ValueError as error:
        raise SceneError(f"{urdf}: MuJoCo cannot compile the URDF: {error}") from error
    finally:
        copy.unlink()
    return spec, model, converted


def _moving_joints(model: mujoco.MjModel, body: int) -> list[int]:
    """Hinge and slide joints of ``body``."""
    first, count = model.body_jntadr[body], model.body_jntnum[body]
    return [j for j in range(first, first + count) if int(model.jnt_type[j]) in MOVING]


def find_arms(model: mujoco.MjModel, tips: Mapping[str, str] | None = None) -> tuple[FoundArm, ...]:
    """The arms of ``model``: for each tip body (given by name, or every body where the tree of
    moving joints branches or ends), the joints up to the nearest branching body above it.

    Chains of fewer than :data:`MIN_ARM_JOINTS` joints, the start of a longer chain, or named like
    legs, fingers or a head (:data:`NOT_ARM`), are left out unless their tip is given; a chain's
    trailing gripper joints (:data:`GRIPPER`) are not the arm's, its hand is the body they hang from.

    Raises:
        SceneError: A given tip is not a body of the model.
    """
    moving_below = np.zeros(model.nbody, dtype=int)  # moving joints in each body's subtree
    for body in range(model.nbody - 1, 0, -1):
        moving_below[body] += len(_moving_joints(model, body))
        moving_below[model.body_parentid[body]] += moving_below[body]
    branches = np.zeros(model.nbody, dtype=int)  # children whose subtree moves
    for body in range(1, model.nbody):
        if moving_below[body] > 0:
            branches[model.body_parentid[body]] += 1

    def chain(tip: int) -> list[int]:
        joints: list[int] = []
        body = tip
        while body > 0:
            joints = _moving_joints(model, body) + joints
            body = model.body_parentid[body]
            if branches[body] > 1:
                break
        return joints

    if tips:
        named = {}
        for arm, tip_name in tips.items():
            tip = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, tip_name)
            if tip < 0:
                raise SceneError(f"arm {arm!r}: no body named {tip_name!r} in the model")
            named[arm] = (tip, chain(tip))
    else:
        # chain -> its tip: the body a gripper's joints hang from, else the deepest body that
        # ends the chain and is not part of a gripper (bodies are numbered depth-first)
        deepest: dict[tuple[int, ...], int] = {}
        hands: set[tuple[int, ...]] = set()
        for tip in range(1, model.nbody):
            if branches[tip] == 1:  # the moving tree goes on below: not the end of a chain
                continue
            joints = chain(tip)
            gripped = bool(joints) and GRIPPER.search(model.joint(joints[-1]).name) is not None
            while joints and GRIPPER.search(model.joint(joints[-1]).name):
                tip = int(model.body_parentid[model.jnt_bodyid[joints.pop()]])
            key = tuple(joints)
            if key in hands or (key in deepest and GRIPPER.search(model.body(tip).name)):
                continue
            deepest[key] = tip
            if gripped:
                hands.add(key)
        named = {}
        for joints_key, tip in deepest.items():
            if any(
                other[: len(joints_key)] == joints_key for other in deepest if len(other) > len(joints_key)
            ):
                continue  # a link hanging off the middle of a longer chain (a camera, a display)
            joints = list(joints_key)
            names = [model.joint(j).name for j in joints] + [model.body(tip).name]
            if len(joints) >= MIN_ARM_JOINTS and not any(NOT_ARM.search(n) for n in names):
                named[_arm_name(model.body(tip).name, named)] = (tip, joints)
    return tuple(
        FoundArm(arm, tuple(model.joint(j).name for j in joints), model.body(tip).name)
        for arm, (tip, joints) in named.items()
    )


def _arm_name(tip: str, taken: Mapping[str, object]) -> str:
    lower = tip.lower()
    side = next(
        (
            s
            for s, pattern in (("left", r"left|(?:^|_)l(?:_|$)"), ("right", r"right|(?:^|_)r(?:_|$)"))
            if re.search(pattern, lower)
        ),
        "arm",
    )
    name, k = side, 2
    while name in taken:
        name, k = f"{side}{k}", k + 1
    return name


def _home(model: mujoco.MjModel) -> np.ndarray:
    """(nq,) the home posture: every limited hinge or slide joint at 0 when that lies inside its
    range by at least :data:`HOME_MARGIN` of the range, else at the middle of its range (a joint
    resting on its limit would make the IK's limit and freezing constraints contradict)."""
    qpos = model.qpos0.copy()
    for j in range(model.njnt):
        if int(model.jnt_type[j]) in MOVING and model.jnt_limited[j]:
            low, high = model.jnt_range[j]
            margin = HOME_MARGIN * (high - low)
            qpos[model.jnt_qposadr[j]] = 0.0 if low + margin <= 0.0 <= high - margin else 0.5 * (low + high)
    return qpos


def _add_servos_and_sites(
    spec: mujoco.MjSpec, model: mujoco.MjModel, arms: tuple[FoundArm, ...]
) -> dict[str, list[str]]:
    """Position servos on every hinge and slide joint, gravity compensation, the home keyframe and
    a hand site per arm, added to ``spec`` (which compiled to ``model``); returns each arm's
    actuator names."""
    data = mujoco.MjData(model)
    home = _home(model)
    data.qpos[:] = home
    mujoco.mj_forward(model, data)
    inertia = np.zeros((model.nv, model.nv))
    mujoco.mj_fullM(model, data, inertia)
    for body in spec.bodies:
        body.gravcomp = 1.0
    owner = {joint: arm.name for arm in arms for joint in arm.joints}
    actuators: dict[str, list[str]] = {arm.name: [] for arm in arms}
    ctrl = []
    omega = 2.0 * math.pi * SERVO_HZ
    for j in range(model.njnt):
        if int(model.jnt_type[j]) not in MOVING:
            continue
        joint = model.joint(j).name
        mass = max(float(inertia[model.jnt_dofadr[j], model.jnt_dofadr[j]]), 1e-4)
        kp = mass * omega**2
        actuator = spec.add_actuator(name=f"{owner.get(joint, 'hold')}_{joint}", target=joint)
        actuator.trntype = mujoco.mjtTrn.mjTRN_JOINT
        actuator.set_to_position(kp=kp, kv=2.0 * math.sqrt(kp * mass))
        if model.jnt_limited[j]:
            actuator.ctrlrange = model.jnt_range[j]
            actuator.ctrllimited = mujoco.mjtLimited.mjLIMITED_TRUE
        if joint in owner:
            actuators[owner[joint]].append(actuator.name)
        ctrl.append(home[model.jnt_qposadr[j]])
    for arm in arms:
        actuators[arm.name] = [f"{arm.name}_{joint}" for joint in arm.joints]
        spec.body(arm.tip).add_site(
            name=f"{arm.name}_hand_site", size=[0.01, 0.01, 0.01], rgba=[1, 0.6, 0, 0.6]
        )
    spec.add_key(name="home", qpos=home, ctrl=np.array(ctrl))
    return actuators


def _robot_toml(name: str, arms: tuple[FoundArm, ...], actuators: Mapping[str, list[str]]) -> str:
    def strings(values: list[str] | tuple[str, ...]) -> str:
        return "[" + ", ".join(f'"{v}"' for v in values) + "]"

    lines = [
        f"# {name}, imported from its URDF by `vmp-studio robot import`: check the arms and edit the names.",
        "",
        "[robot]",
        f'name = "{name}"',
        'home_keyframe = "home"',
    ]
    for arm in arms:
        lines += [
            "",
            f"[arms.{arm.name}]",
            f"joints = {strings(arm.joints)}",
            f"actuators = {strings(actuators[arm.name])}",
            f'end_effector_site = "{arm.name}_hand_site"',
        ]
    return "\n".join(lines) + "\n"


def _lowest(model: mujoco.MjModel, data: mujoco.MjData, bodies: set[int]) -> float:
    """Lowest point [m] of the bounding spheres of the geoms of ``bodies``."""
    heights = [
        float(data.geom_xpos[g][2] - model.geom_rbound[g])
        for g in range(model.ngeom)
        if model.geom_bodyid[g] in bodies
    ]
    return min(heights, default=0.0)


def _scene_xml(model: mujoco.MjModel, arms: tuple[FoundArm, ...], name: str) -> str:
    """A scene with a floor under the robot's lowest point and a table ahead of the hands, its top
    :data:`TABLE_CLEARANCE` below the lowest part of any hand (fingers included) at home."""
    data = mujoco.MjData(model)
    mujoco.mj_resetDataKeyframe(model, data, model.key("home").id)
    mujoco.mj_forward(model, data)
    tips = [model.body(arm.tip).id for arm in arms]
    hands = {b for b in range(model.nbody) if any(_descends(model, b, tip) for tip in tips)}
    centre = np.mean([data.site_xpos[model.site(f"{arm.name}_hand_site").id] for arm in arms], axis=0)
    top = _lowest(model, data, hands) - TABLE_CLEARANCE
    floor = min(_lowest(model, data, set(range(1, model.nbody))), top - 0.3)
    half_height = 0.5 * (top - floor)
    return f"""<!-- {name} on a floor, a table below and ahead of its hands (written by vmp-studio robot import). -->
<mujoco model="{name} table">
  <include file="robot.xml"/>
  <option timestep="0.002" integrator="implicitfast"/>
  <worldbody>
    <light pos="0 0 3" dir="0 0 -1" directional="true"/>
    <geom name="floor" type="plane" size="0 0 0.05" pos="0 0 {floor:.4f}" rgba="0.25 0.3 0.35 1"/>
    <body name="table" pos="{centre[0] + 0.3:.4f} {centre[1]:.4f} {floor + half_height:.4f}">
      <geom name="table_top" type="box" size="0.25 0.5 {half_height:.4f}" rgba="0.62 0.45 0.3 1"/>
    </body>
  </worldbody>
</mujoco>
"""


def _descends(model: mujoco.MjModel, body: int, ancestor: int) -> bool:
    """Whether ``body`` is ``ancestor`` or lies in its subtree."""
    while body > 0 and body != ancestor:
        body = int(model.body_parentid[body])
    return body == ancestor


def _reach_error(scene: Scene, arm: str) -> float:
    """Distance [m] of ``arm``'s hand from its test target after :data:`REACH_SECONDS` of the
    studio's task-space control towards it."""
    scene.reset_home()
    start = site_pose(scene, arm)
    target = start[:3] + TEST_REACH
    controller = TaskSpaceController(scene, (arm,))
    steps = max(1, round(controller.ik_dt / scene.model.opt.timestep))
    for _ in range(round(REACH_SECONDS / controller.ik_dt)):
        controller.command({arm: (target, start[3:])})
        mujoco.mj_step(scene.model, scene.data, steps)
        if not np.isfinite(scene.data.qpos).all():
            return math.inf
    return float(np.linalg.norm(site_pose(scene, arm)[:3] - target))


def import_urdf(
    urdf: Path,
    folder: Path,
    name: str | None = None,
    tips: Mapping[str, str] | None = None,
    packages: Mapping[str, Path] | None = None,
) -> ImportedRobot:
    """Imports ``urdf`` into ``folder`` (created; files of an earlier import are replaced).

    Args:
        urdf: The robot's URDF file.
        folder: Where the robot's files go.
        name: The robot's name (default: the URDF's).
        tips: Arm name -> the body its hand site goes on (default: :func:`find_arms` decides).
        packages: Folder of each ``package://`` name the URDF's meshes use, where it is not one
            of the URDF's parent folders.

    Raises:
        SceneError: The URDF cannot be read or compiled, a mesh is missing, or no arm is found.
    """
    started = time.perf_counter()
    urdf, folder = Path(urdf).resolve(), Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    spec, model, converted = _compile_urdf(urdf, folder, packages or {})
    name = name or spec.modelname or urdf.stem
    arms = find_arms(model, tips)
    if not arms:
        raise SceneError(
            f"{urdf}: no arm found (a chain of at least {MIN_ARM_JOINTS} joints that is not a leg, finger or "
            "head); name each arm's last link with --arm NAME=LINK"
        )
    actuators = _add_servos_and_sites(spec, model, arms)
    spec.modelname = name
    (folder / "robot.xml").write_text(spec.to_xml())
    (folder / "robot.toml").write_text(_robot_toml(name, arms, actuators))
    scene_path = folder / "scene_table.xml"
    scene_path.write_text(_scene_xml(spec.compile(), arms, name))
    scene = Scene.load(scene_path)
    errors = {arm.name: _reach_error(scene, arm.name) for arm in arms}
    return ImportedRobot(folder, scene_path, arms, converted, errors, time.perf_counter() - started)
