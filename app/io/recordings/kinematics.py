"""Joint space to task space: hand poses of a scene's arm by MuJoCo forward kinematics.

The columns of a joint-space demonstration are the arm's joints in the order of its
``robot.toml``; every other joint of the model stays at the home keyframe. A pose is
[x, y, z in m, qw, qx, qy, qz] of the arm's end-effector site in the world frame, the quaternion
in MuJoCo's (w, x, y, z) order as the task-space skills use it, made continuous in sign.
"""

from __future__ import annotations

from collections.abc import Sequence

import mujoco
import numpy as np
import numpy.typing as npt

from app.io.demos import Demo
from app.io.recordings.errors import JointLimitError, RecordingError
from app.sim.kinematics import forward_kinematics as poses_of_joints
from app.sim.kinematics import joint_limits
from app.sim.scene import Scene
from vmp import quaternion as quat


def joint_units(model: mujoco.MjModel, joint: int) -> str:
    """``rad`` for a hinge joint, ``m`` for a slide joint."""
    return "m" if int(model.jnt_type[joint]) == int(mujoco.mjtJoint.mjJNT_SLIDE) else "rad"


def check_joint_limits(scene: Scene, arm: str, positions: np.ndarray, where: str) -> None:
    """Raises JointLimitError if a position of (n, j) ``positions`` lies outside its joint's range.

    The message names the sample, the joint, the value and the range, in [rad] or [m] (the
    first joint, in the arm's order, with a position outside).
    """
    limits = joint_limits(scene, arm)  # (j, 2), infinite for an unlimited joint
    columns, rows = np.nonzero(((positions < limits[:, 0]) | (positions > limits[:, 1])).T)
    if len(columns):
        row, column = int(rows[0]), int(columns[0])
        name = scene.config.arms[arm].joints[column]
        units = joint_units(scene.model, mujoco.mj_name2id(scene.model, mujoco.mjtObj.mjOBJ_JOINT, name))
        low, high = limits[column]
        raise JointLimitError(
            f"{where}, sample {row}: joint {name!r} is at {positions[row, column]:.6g} {units}, "
            f"outside its range [{low:g}, {high:g}] {units}"
        )


def forward_kinematics(
    scene: Scene, arm: str, positions: npt.ArrayLike, where: str = "joint positions"
) -> np.ndarray:
    """(n, 7) poses of ``arm``'s end-effector site for (n, j) joint ``positions``.

    Args:
        scene: The loaded scene (its ``data`` is left untouched).
        arm: The arm's name in the scene's ``robot.toml``.
        positions: (n, j) positions [rad or m] of the arm's j joints, in ``robot.toml`` order.
        where: What the messages name.

    Raises:
        RecordingError: Not j columns (the message lists the arm's joints).
        JointLimitError: A position outside its joint's range.
    """
    scene.arm(arm)  # an unknown arm: SceneError listing the arms
    joints = scene.config.arms[arm].joints
    q = np.asarray(positions, dtype=float)
    if q.ndim != 2 or q.shape[1] != len(joints):
        raise RecordingError(
            f"{where}: forward kinematics of arm {arm!r} needs {len(joints)} columns, one per joint "
            f"({', '.join(joints)}), got shape {q.shape}"
        )
    check_joint_limits(scene, arm, q, where)
    out = poses_of_joints(scene, arm, q)
    out[:, 3:] = quat.make_continuous(out[:, 3:])
    return out


def to_task_space(demos: Sequence[Demo], scene: Scene, arm: str) -> list[Demo]:
    """The joint-space ``demos`` (n, j) as hand-pose demonstrations (n, 7), times unchanged."""
    return [(name, t, forward_kinematics(scene, arm, y, f"demonstration {name!r}")) for name, t, y in demos]


def checked_joint_angles(demos: Sequence[Demo], scene: Scene, arm: str) -> list[Demo]:
    """The joint-space ``demos`` (n, j) as they are, after checking they have one column per joint
    of ``arm`` and every angle lies in its joint's range.

    Raises:
        RecordingError: Not j columns (the message lists the arm's joints).
        JointLimitError: An angle outside its joint's range (naming the sample, joint and range).
    """
    scene.arm(arm)  # an unknown arm: SceneError listing the arms
    joints = scene.config.arms[arm].joints
    for name, _, values in demos:
        where = f"demonstration {name!r}"
        if values.ndim != 2 or values.shape[1] != len(joints):
            raise RecordingError(
                f"{where}: a joint-space skill of arm {arm!r} takes {len(joints)} columns, one per joint "
                f"({', '.join(joints)}), got shape {values.shape}"
            )
        check_joint_limits(scene, arm, values, where)
    return list(demos)
