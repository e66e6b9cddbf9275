"""Joint trajectories of an arm for a path of hand poses: IK within the joints' limits, and FK.

:func:`solve_joint_trajectory` solves the IK of each pose in turn with the same mink problem as
the live controller (:class:`~app.sim.ik.HandIk`), iterating its QP to convergence and warm
started from the previous pose's solution (the first from the robot's ``home`` keyframe). The
joints stay within their ranges: :class:`mink.ConfigurationLimit` bounds every step, and the
result is clipped to the ranges against rounding. Velocities are finite differences in time.
The :class:`IkReport` compares forward kinematics of the solution with the targets: the worst
position and orientation errors with their phases, and the spans of phases whose poses are out
of reach (farther than the tolerances).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import cast

import mujoco
import numpy as np
import numpy.typing as npt

from app.sim.ik import HandIk
from app.sim.scene import Scene
from vmp import quaternion as quat
from vmp._validate import finite_array, positive

#: Default tolerances of a solved pose: position [m] and orientation [rad] (0.57 degrees).
POSITION_TOLERANCE = 1e-3
ORIENTATION_TOLERANCE = 1e-2
#: Most QPs per pose.
MAX_ITERATIONS = 100
#: A pose counts as solved once its frame-task errors are below these: [m] and [rad].
SOLVED_POSITION = 1e-5
SOLVED_ORIENTATION = 1e-4
#: Steps tried along each QP's direction, largest first (backtracking on the QP's objective).
STEPS = tuple(0.5**k for k in range(7))
#: Relative decrease of the objective below which a pose's solve has converged.
MIN_DECREASE = 1e-9


@dataclass(frozen=True)
class OutOfReach:
    """A run of consecutive poses beyond the tolerances.

    Attributes:
        first_phase, last_phase: Phases of its first and last pose (first > last).
        phase: Phase of its worst pose.
        distance: Position error [m] of that pose (FK of the solution to the target).
        angle: Orientation error [rad] of that pose.
    """

    first_phase: float
    last_phase: float
    phase: float
    distance: float
    angle: float


@dataclass(frozen=True)
class IkReport:
    """How closely forward kinematics of a joint trajectory follows its target poses.

    Attributes:
        position_tolerance: [m] and orientation_tolerance: [rad] a pose must be within.
        worst_position_error: Largest position error [m], at phase ``worst_position_phase``.
        worst_orientation_error: Largest orientation error [rad], at ``worst_orientation_phase``.
        out_of_reach: Runs of poses beyond a tolerance, from phase 1 to 0 (empty: all within).
    """

    position_tolerance: float
    orientation_tolerance: float
    worst_position_error: float
    worst_position_phase: float
    worst_orientation_error: float
    worst_orientation_phase: float
    out_of_reach: tuple[OutOfReach, ...]

    @property
    def within_tolerance(self) -> bool:
        """Whether every pose is within both tolerances."""
        return not self.out_of_reach

    def summary(self) -> str:
        """One line: the worst errors with their phases, and the out-of-reach spans."""
        text = (
            f"worst position error {self.worst_position_error * 1e3:.3f} mm at phase "
            f"{self.worst_position_phase:.3f}, worst orientation error "
            f"{np.rad2deg(self.worst_orientation_error):.3f} deg at phase {self.worst_orientation_phase:.3f}"
        )
        if self.within_tolerance:
            tolerances = (
                f"{self.position_tolerance * 1e3:g} mm and {np.rad2deg(self.orientation_tolerance):.3g} deg"
            )
            return f"{text}; every pose within {tolerances}"
        spans = ", ".join(
            f"phases {r.first_phase:.3f}..{r.last_phase:.3f} (worst {r.distance * 1e3:.1f} mm, "
            f"{np.rad2deg(r.angle):.2f} deg at {r.phase:.3f})"
            for r in self.out_of_reach
        )
        return f"{text}; out of reach: {spans}"


@dataclass(frozen=True)
class JointTrajectory:
    """An arm's joint trajectory for a path of hand poses.

    Attributes:
        arm: The arm's name. joint_names: (j,) its joints, base to hand.
        time: (n,) times in [s]. phase: (n,) phases from 1 to 0.
        positions: (n, j) joint positions [rad or m]. velocities: (n, j) their time derivatives.
        limits: (j, 2) the joints' ranges [lower, upper].
        poses: (n, 7) forward kinematics of ``positions`` [x, y, z in m, qw, qx, qy, qz].
        report: How closely ``poses`` follow the targets.
    """

    arm: str
    joint_names: tuple[str, ...]
    time: np.ndarray
    phase: np.ndarray
    positions: np.ndarray
    velocities: np.ndarray
    limits: np.ndarray
    poses: np.ndarray
    report: IkReport


def joint_limits(scene: Scene, arm: str) -> np.ndarray:
    """(j, 2) ranges [lower, upper] of ``arm``'s joints (infinite for an unlimited joint)."""
    model = scene.model
    joints = [mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, j) for j in scene.config.arms[arm].joints]
    limits = model.jnt_range[joints].copy()
    limits[~model.jnt_limited[joints].astype(bool)] = (-np.inf, np.inf)
    return limits


def forward_kinematics(scene: Scene, arm: str, positions: npt.ArrayLike) -> np.ndarray:
    """(n, 7) hand-site poses [x, y, z in m, qw, qx, qy, qz] of ``arm`` at (n, j) joint ``positions``.

    Every other joint stays at the home keyframe; ``scene.data`` is not touched.
    """
    q = finite_array("joint positions", positions, ndim=2)
    indices = scene.arm(arm)
    if q.shape[1] != len(indices.qpos):
        raise ValueError(f"arm {arm!r} has {len(indices.qpos)} joints, got {q.shape[1]} columns")
    model = scene.model
    data = mujoco.MjData(model)
    data.qpos[:] = model.key_qpos[scene.home_key]
    poses = np.empty((len(q), 7))
    for pose, row in zip(poses, q, strict=True):
        data.qpos[indices.qpos] = row
        mujoco.mj_kinematics(model, data)
        pose[:3] = data.site_xpos[indices.site]
        mujoco.mju_mat2Quat(pose[3:], data.site_xmat[indices.site])
    return poses


def manipulability(scene: Scene, arm: str, positions: npt.ArrayLike) -> np.ndarray:
    """(n,) Yoshikawa's manipulability sqrt(det(J J^T)) of ``arm``'s hand-site position at (n, j)
    joint ``positions`` [m^3 / rad^3 for revolute joints]; 0 at a singularity.

    J (3, j) is the site's translational Jacobian over the arm's joints; every other joint stays
    at the home keyframe; ``scene.data`` is not touched.
    """
    q = finite_array("joint positions", positions, ndim=2)
    indices = scene.arm(arm)
    model = scene.model
    data = mujoco.MjData(model)
    data.qpos[:] = model.key_qpos[scene.home_key]
    jacobian = np.zeros((3, model.nv))
    values = np.empty(len(q))
    for i, row in enumerate(q):
        data.qpos[indices.qpos] = row
        mujoco.mj_kinematics(model, data)
        mujoco.mj_comPos(model, data)
        mujoco.mj_jacSite(model, data, jacobian, None, indices.site)
        arm_jacobian = jacobian[:, indices.qvel]
        values[i] = math.sqrt(max(0.0, float(np.linalg.det(arm_jacobian @ arm_jacobian.T))))
    return values


def solve_joint_trajectory(
    scene: Scene,
    arm: str,
    poses: npt.ArrayLike,
    time: npt.ArrayLike,
    phase: npt.ArrayLike,
    position_tolerance: float = POSITION_TOLERANCE,
    orientation_tolerance: float = ORIENTATION_TOLERANCE,
) -> JointTrajectory:
    """IK of (n, 7) hand ``poses`` [x, y, z in m, qw, qx, qy, qz] (world) for ``arm``, in turn.

    Args:
        scene: Loaded scene (its model and home keyframe; ``scene.data`` is not touched).
        time: (n,) increasing times [s] of the poses (for the velocities).
        phase: (n,) their phases (for the report).
        position_tolerance: Position error [m] beyond which a pose counts as out of reach.
        orientation_tolerance: Orientation error [rad] beyond which a pose counts as out of reach.

    Raises:
        ValueError: Shapes disagree, times do not increase, a quaternion is zero, or a
            tolerance is not positive.
    """
    targets = finite_array("poses", poses, ndim=2).copy()  # normalised below
    t, x = finite_array("time", time, ndim=1), finite_array("phase", phase, ndim=1)
    if targets.shape[1] != 7 or not len(targets) == len(t) == len(x) >= 2:
        raise ValueError(
            f"need (n, 7) poses, (n,) times and phases with n >= 2, got {targets.shape}, {t.shape}, {x.shape}"
        )
    if np.any(np.diff(t) <= 0.0):
        raise ValueError("the times of the poses must increase strictly")
    positive("position_tolerance", position_tolerance)
    positive("orientation_tolerance", orientation_tolerance)
    norms = np.linalg.norm(targets[:, 3:], axis=1)
    if np.any(norms == 0.0):
        raise ValueError(f"the pose at phase {x[np.argmin(norms)]:.3f} has a zero quaternion")
    targets[:, 3:] /= norms[:, None]
    ik = _home_ik(scene, arm)
    qpos = scene.arm(arm).qpos
    limits = joint_limits(scene, arm)
    positions = np.empty((len(targets), len(qpos)))
    for row, target in zip(positions, targets, strict=True):
        ik.set_targets(np.concatenate([target[3:], target[:3]])[None])  # mink's SE3 layout
        _converge(ik)
        row[:] = np.clip(ik.configuration.q[qpos], limits[:, 0], limits[:, 1])
    reached = forward_kinematics(scene, arm, positions)
    report = _report(targets, reached, x, position_tolerance, orientation_tolerance)
    return JointTrajectory(
        arm=arm,
        joint_names=scene.config.arms[arm].joints,
        time=t,
        phase=x,
        positions=positions,
        velocities=cast(np.ndarray, np.gradient(positions, t, axis=0)),
        limits=limits,
        poses=reached,
        report=report,
    )


def _home_ik(scene: Scene, arm: str) -> HandIk:
    """A :class:`HandIk` of ``arm`` whose configuration is the home keyframe."""
    ik = HandIk(scene, (arm,))
    ik.configuration.update(scene.model.key_qpos[scene.home_key])
    return ik


def _converge(ik: HandIk) -> None:
    """Steps of the QP from the current configuration until the pose is solved (errors below
    :data:`SOLVED_POSITION`, :data:`SOLVED_ORIENTATION`) or no step along the QP's direction
    lowers the tasks' objective by :data:`MIN_DECREASE` (a target out of reach: its closest
    configuration), at most :data:`MAX_ITERATIONS` QPs.

    Each QP step (dt = 1: the whole error at once) is halved until it lowers the objective, so
    the solve never overshoots an unreachable target into oscillation.
    """
    configuration, model = ik.configuration, ik.configuration.model
    cost = _objective(ik)
    for _ in range(MAX_ITERATIONS):
        (task,) = ik.frame_tasks.values()
        error = task.compute_error(configuration)  # (6,) position [m], orientation [rad]
        if np.linalg.norm(error[:3]) < SOLVED_POSITION and np.linalg.norm(error[3:]) < SOLVED_ORIENTATION:
            return
        start = configuration.q.copy()
        velocity = ik.velocity(1.0)
        for step in STEPS:
            q = start.copy()
            mujoco.mj_integratePos(model, q, velocity, step)
            configuration.update(q)
            lowered = _objective(ik)
            if lowered < cost:
                break
        else:
            configuration.update(start)
            return
        if cost - lowered <= MIN_DECREASE * cost:
            return
        cost = lowered


def _objective(ik: HandIk) -> float:
    """The QP's least-squares objective at the current configuration: sum of |cost * error|^2."""
    tasks = [*ik.frame_tasks.values(), ik.posture_task]
    return float(sum(np.sum((task.cost * task.compute_error(ik.configuration)) ** 2) for task in tasks))


def _report(
    targets: np.ndarray, reached: np.ndarray, phase: np.ndarray, position_tol: float, orientation_tol: float
) -> IkReport:
    distance = np.linalg.norm(reached[:, :3] - targets[:, :3], axis=1)  # (n,)
    angle = quat.geodesic_distance(reached[:, 3:], targets[:, 3:])  # (n,)
    missed = (distance > position_tol) | (angle > orientation_tol)
    edges = np.flatnonzero(np.diff(np.concatenate([[0], missed.astype(int), [0]])))  # starts, ends
    score = distance / position_tol + angle / orientation_tol  # how far beyond, in tolerances
    runs = []
    for start, end in zip(edges[::2], edges[1::2], strict=True):
        worst = start + int(np.argmax(score[start:end]))
        runs.append(
            OutOfReach(
                float(phase[start]),
                float(phase[end - 1]),
                float(phase[worst]),
                float(distance[worst]),
                float(angle[worst]),
            )
        )
    p, o = int(np.argmax(distance)), int(np.argmax(angle))
    return IkReport(
        position_tolerance=position_tol,
        orientation_tolerance=orientation_tol,
        worst_position_error=float(distance[p]),
        worst_position_phase=float(phase[p]),
        worst_orientation_error=float(angle[o]),
        worst_orientation_phase=float(phase[o]),
        out_of_reach=tuple(runs),
    )
