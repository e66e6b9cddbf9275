"""Task-space control of one or both arms: differential IK (mink) on top of the joint position servos.

Each control tick, :class:`TaskSpaceController` loads the measured ``data.qpos`` into the
:class:`mink.Configuration` of a :class:`~app.sim.ik.HandIk` (the scene's own model, a frame task
per controlled hand site, a posture task to the ``home`` keyframe, the joints' limits, every
other dof frozen), solves one differential-IK QP and writes the resulting joint positions into
the arm's position actuators (``ctrl`` = joint target; their PD gains do the tracking).

Holding still costs no QP: the solution depends only on the measured joints and the frame
targets, so when neither moved since the last solve (no joint by more than :data:`STILL_QPOS`,
the targets equal) the last joint command is written again. A push, a new target or a reset
moves them and the next tick solves again.

Feed-forward: a desired twist (linear [m/s], world-frame angular [rad/s]) moves the frame
target one step ahead, ``p + v * ik_dt`` and ``exp(omega * ik_dt) * q``, so with the default
task gain of 1 the commanded joints are the IK solution of the next tick's desired pose.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass

import mujoco
import numpy as np
import numpy.typing as npt

from app.sim.grasp import Grasp
from app.sim.ik import HandIk
from app.sim.scene import Scene
from vmp import quaternion as quat
from vmp.exceptions import QuaternionError
from vmp.phase import LinearPhase
from vmp.taskspace import TaskSpaceVMP

Target = tuple[npt.ArrayLike, npt.ArrayLike]

#: Largest joint change in [rad] since the last solve that still counts as not moved: an arm
#: resting at its home posture drifts by 1e-12 rad per tick, one holding another pose creeps
#: towards home through the posture task's null space by about 4e-7 rad per tick, which then
#: solves every 25th tick (1e-5 rad at the joints is about 6 um at the hand).
STILL_QPOS = 1e-5


def site_pose(scene: Scene, arm: str) -> np.ndarray:
    """(7,) current pose [x, y, z in m, qw, qx, qy, qz] of ``arm``'s end-effector site (world)."""
    site = scene.arm(arm).site
    wxyz = np.empty(4)
    mujoco.mju_mat2Quat(wxyz, scene.data.site_xmat[site])
    return np.concatenate([scene.data.site_xpos[site], wxyz])


def _rotate_in_world(out: np.ndarray, wxyz: np.ndarray, rotvec: np.ndarray) -> None:
    """Writes exp(rotvec) * wxyz into ``out`` (4,): ``wxyz`` turned by the world-frame ``rotvec`` [rad].

    MuJoCo's scalar quaternion routines: this runs twice per control tick, where numpy's
    per-call overhead on 4-vectors cost more than the IK's own arithmetic.
    """
    turn = np.empty(4)
    angle = float(np.linalg.norm(rotvec))
    if angle > 0.0:
        mujoco.mju_axisAngle2Quat(turn, rotvec / angle, angle)
    else:
        turn[:] = (1.0, 0.0, 0.0, 0.0)
    mujoco.mju_mulQuat(out, turn, np.ascontiguousarray(wxyz, dtype=float))


class TaskSpaceController:
    """Differential-IK pose control of the hands of ``arms``, one QP per :meth:`command`.

    Args:
        scene: Loaded scene; its ``data`` is read (qpos) and written (ctrl).
        arms: Names of the controlled arms, e.g. ("right",) or ("left", "right").
        ik_dt: IK integration step in [s]; use the control period (also the look-ahead of the
            feed-forward velocity).
        position_cost: Frame-task cost of the position error [1/m].
        orientation_cost: Frame-task cost of the orientation error [1/rad].
        posture_cost: Posture-task cost [1/rad] towards the home keyframe (null-space bias).
        damping: Levenberg-Marquardt damping of the QP (keeps steps bounded near singularities).
    """

    def __init__(
        self,
        scene: Scene,
        arms: Sequence[str] = ("right",),
        ik_dt: float = 0.01,
        position_cost: float = 1.0,
        orientation_cost: float = 0.5,
        posture_cost: float = 1e-3,
        damping: float = 1e-4,
    ) -> None:
        self.scene = scene
        self.arms = tuple(arms)
        self.ik_dt = ik_dt
        self.ik = HandIk(scene, self.arms, position_cost, orientation_cost, posture_cost, damping)
        arm_indices = [scene.arm(arm) for arm in self.arms]
        self._qpos = np.concatenate([indices.qpos for indices in arm_indices])  # command's layout
        self._actuators = np.concatenate([indices.actuators for indices in arm_indices])
        #: QPs solved so far (a held pose solves none after the first).
        self.solves = 0
        self._last: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None  # qpos, targets, command

    def command(
        self, targets: Mapping[str, Target], velocities: Mapping[str, npt.ArrayLike] | None = None
    ) -> np.ndarray:
        """One differential-IK step from the measured joints; writes the arms' ``data.ctrl``.

        Args:
            targets: Per controlled arm, (position (3,) in m, unit quaternion (4,) wxyz) in world.
            velocities: Optional per-arm (6,) desired twist [vx, vy, vz in m/s, wx, wy, wz in
                rad/s] (world frame), used as feed-forward by a one-step-ahead target.

        Returns:
            (sum of n_joints,) commanded joint positions in [rad], arms in ``self.arms`` order.
        """
        data = self.scene.data
        goals = np.empty((len(self.arms), 7))  # mink.SE3 layout: [qw, qx, qy, qz, x, y, z]
        for target, arm in zip(goals, self.arms, strict=True):
            position, wxyz = (np.asarray(v, dtype=float) for v in targets[arm])
            if velocities is not None and arm in velocities:
                twist = np.asarray(velocities[arm], dtype=float)
                position = position + twist[:3] * self.ik_dt
                _rotate_in_world(target[:4], wxyz, twist[3:] * self.ik_dt)
            else:
                target[:4] = wxyz
            if mujoco.mju_normalize4(target[:4]) == 0.0:
                raise QuaternionError(f"target orientation of arm {arm!r} is a zero quaternion")
            target[4:] = position
        last = self._last
        if last is not None and np.array_equal(goals, last[1]) and _still(data.qpos, last[0]):
            return self._write(last[2])
        self.ik.configuration.update(data.qpos)
        self.ik.set_targets(goals)
        velocity = self.ik.velocity(self.ik_dt)
        self.solves += 1
        q = self.ik.configuration.integrate(velocity, self.ik_dt)
        commanded = q[self._qpos]
        self._last = (data.qpos.copy(), goals, commanded)
        return self._write(commanded)

    def _write(self, commanded: np.ndarray) -> np.ndarray:
        """Writes the arms' joint command (``command``'s layout) into ``data.ctrl``; returns a copy."""
        self.scene.data.ctrl[self._actuators] = commanded
        return commanded.copy()


def _still(qpos: np.ndarray, before: np.ndarray) -> bool:
    """Whether no joint moved by more than :data:`STILL_QPOS` since ``before``."""
    return bool(np.max(np.abs(qpos - before), initial=0.0) <= STILL_QPOS)


@dataclass(frozen=True)
class Execution:
    """Record of a played skill, sampled at the control instants (before each command).

    Attributes:
        times: (n,) time in [s] since the skill's start.
        desired: (n, 7) desired hand poses [x, y, z in m, qw, qx, qy, qz].
        actual: (n, 7) measured hand-site poses, same layout.
    """

    times: np.ndarray
    desired: np.ndarray
    actual: np.ndarray

    @property
    def position_error(self) -> np.ndarray:
        """(n,) distance in [m] between desired and actual hand positions."""
        return np.linalg.norm(self.desired[:, :3] - self.actual[:, :3], axis=1)

    @property
    def orientation_error(self) -> np.ndarray:
        """(n,) rotation angle in [rad] between desired and actual hand orientations."""
        return quat.geodesic_distance(self.desired[:, 3:], self.actual[:, 3:])


def execute(
    scene: Scene,
    skill: TaskSpaceVMP,
    arm: str = "right",
    control_dt: float = 0.01,
    duration: float | None = None,
    hold: float = 0.5,
    approach: float = 2.0,
    observe: Callable[[Scene], None] | None = None,
) -> Execution:
    """Play ``skill`` with ``arm`` from its start pose to its goal in simulated time.

    The hand first moves to the skill's start pose under the same controller (at most
    ``approach`` seconds, stopping early once within 1 mm and 0.5 degrees); that phase is not
    recorded. Then the phase runs linearly from 1 to 0 over ``duration`` and the goal is held
    for ``hold`` seconds. MuJoCo steps at the model's timestep, the controller every
    ``control_dt`` (rounded to whole steps).

    In a scene with a "grasp" weld on ``arm``'s hand (:class:`~app.sim.grasp.Grasp`, a weld,
    not a simulated gripper: the hands have fixed fingers), the object is welded to the hand at
    the start of the motion if the hand touches it, and let go when the phase reaches 0.

    Args:
        scene: Loaded scene, in the state to start from (e.g. after ``reset_home()``).
        skill: Fitted task-space VMP (poses in the world frame, metres).
        arm: Arm that plays the skill; the other arms keep their actuator targets.
        control_dt: Control period in [s].
        duration: Motion duration T in [s]; default ``skill.duration`` (others rescale time).
        hold: Time in [s] the goal is held after the motion ends.
        approach: Maximum time in [s] to reach the start pose.
        observe: Called with ``scene`` after each recorded control period (e.g. to log an
            object's path).

    Returns:
        The record of the played motion and hold.
    """
    model, data = scene.model, scene.data
    substeps = max(1, round(control_dt / model.opt.timestep))
    control_dt = substeps * model.opt.timestep
    phase = LinearPhase(skill.duration if duration is None else duration)
    controller = TaskSpaceController(scene, (arm,), ik_dt=control_dt)
    start = skill.mean([1.0])[0]
    for _ in range(round(approach / control_dt)):
        pose = site_pose(scene, arm)
        if np.linalg.norm(pose[:3] - start[:3]) < 1e-3 and quat.geodesic_distance(
            pose[3:], start[3:]
        ) < np.deg2rad(0.5):
            break
        controller.command({arm: (start[:3], start[3:])})
        mujoco.mj_step(model, data, substeps)
    grasp = Grasp.of(scene, arm)
    if grasp is not None:
        grasp.attach()
    times = np.arange(round((phase.duration + hold) / control_dt) + 1) * control_dt
    x = phase.phase(times)
    desired = skill.mean(x)
    twists = phase.to_time_derivative(skill.velocity(x, time=False), 1)
    twists[x <= 0.0] = 0.0
    actual = np.empty_like(desired)
    for k in range(len(times)):
        actual[k] = site_pose(scene, arm)
        if grasp is not None and x[k] <= 0.0:
            grasp.release()
        controller.command({arm: (desired[k, :3], desired[k, 3:])}, {arm: twists[k]})
        mujoco.mj_step(model, data, substeps)
        if observe is not None:
            observe(scene)
    return Execution(times=times, desired=desired, actual=actual)
