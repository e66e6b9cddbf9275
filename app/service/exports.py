"""Skills out, to where robots run them: a generated motion as files.

A motion is the skill's mean, or one sample drawn with a seed, at ``rate`` Hz over the skill's
duration T: times 0, 1/rate, 2/rate, ... and T itself (the last step may be shorter), phases
x = 1 - t / T. Its velocity is the model's for the mean and central finite differences in time
for a sample (linear [m/s]; angular [rad/s] in the world frame from consecutive quaternions).

Formats (:data:`EXPORT_FORMATS`): the task-space ``csv``, ``npz`` and ``json`` of
:mod:`app.io.trajectories`; the arm's joint trajectory (``joints-csv``, ``joints-npz``,
``joints-json``, :mod:`app.io.exports.joint_files`), solved by IK within the joints' limits
(:func:`app.sim.kinematics.solve_joint_trajectory`) for the skill's robot and arm; and ``mcap``:
ROS 2 messages of the poses and the joint trajectory (:mod:`app.io.exports.trajectory_mcap`).
Joints and MCAP need a taskspace skill (a position skill's values are not hand poses); a
taskspace skill always has an arm (``right`` unless created with another), and one without a
scene uses the robot of the default scene, as its arm was checked against
(:func:`app.service.skills.check_place`).
"""

from __future__ import annotations

import math
import threading
from dataclasses import dataclass, replace
from typing import Literal, cast, get_args

import numpy as np

from app.errors import ConflictError
from app.io.exports import JOINT_FORMATS, JointFormat, encode_joints, encode_trajectory_mcap
from app.io.trajectories import TRAJECTORY_FORMATS, TrajectoryFile, TrajectoryFormat, encode_trajectory
from app.service.skills import MAX_STEPS, Skills
from app.service.views import SkillView, Trajectory
from app.sim.kinematics import IkReport, JointTrajectory, solve_joint_trajectory
from app.sim.scene import Scene
from vmp import quaternion as quat
from vmp.exceptions import ConfigError

ExportFormat = Literal["csv", "npz", "json", "mcap", "joints-csv", "joints-npz", "joints-json"]
#: Formats of :meth:`Exports.export`.
EXPORT_FORMATS: tuple[ExportFormat, ...] = get_args(ExportFormat)
MotionKind = Literal["mean", "sample"]
#: What an export holds: the skill's mean, or one sample drawn with a seed.
MOTION_KINDS: tuple[MotionKind, ...] = get_args(MotionKind)
#: Highest export rate [Hz].
MAX_RATE = 1000.0
#: Rate [Hz] at which :meth:`Exports.reach` checks a motion (a pose every 20 ms).
REACH_RATE = 50.0
#: Scene of a skill without one (the scene its arm is checked against).
DEFAULT_SCENE = "reach"


def export_times(duration: float, rate: float) -> np.ndarray:
    """(n,) times [s]: 0, 1/rate, ... up to ``duration`` [s], and ``duration`` itself.

    Raises:
        ConfigError: ``rate`` is not in (0, :data:`MAX_RATE`] Hz, or the motion would have more
            than :data:`MAX_STEPS` poses (the message names the highest rate for this duration).
    """
    if isinstance(rate, bool) or not isinstance(rate, int | float) or not 0.0 < rate <= MAX_RATE:
        raise ConfigError(f"rate must be a number in (0, {MAX_RATE:g}] Hz, got {rate!r}")
    n = math.floor(duration * rate + 1e-9) + 1  # samples k / rate <= duration
    last = (n - 1) / rate
    extra = last < duration - 1e-9
    if n + extra > MAX_STEPS:
        highest = (MAX_STEPS - 1) / duration
        raise ConfigError(
            f"rate * duration = {rate:g} Hz * {duration:.4g} s gives {n + extra} poses; an export holds "
            f"at most {MAX_STEPS}: choose a rate of at most {math.floor(highest * 1000) / 1000:g} Hz"
        )
    times = np.arange(n) / rate
    return np.append(times, duration) if extra else times


def finite_velocity(kind: str, time: np.ndarray, values: np.ndarray) -> np.ndarray:
    """(n, d') velocity per second of (n, d) ``values`` at (n,) ``time`` [s] by central differences.

    Taskspace poses [x, y, z, qw, qx, qy, qz] give linear [m/s] and world-frame angular [rad/s]
    velocities (rotation vectors of q[k+1] q[k-1]^-1 over the time between them; one-sided at
    the ends); other values their plain derivatives.
    """
    if kind != "taskspace":
        return cast(np.ndarray, np.gradient(values, time, axis=0))
    linear = cast(np.ndarray, np.gradient(values[:, :3], time, axis=0))
    q = quat.make_continuous(values[:, 3:])
    after, before = np.r_[1 : len(q), len(q) - 1], np.r_[0, 0 : len(q) - 1]  # neighbours of each row
    turn = quat.log(quat.multiply(q[after], quat.conjugate(q[before])))  # (n, 3) rotation vectors
    angular = turn / (time[after] - time[before])[:, None]
    return np.hstack([linear, angular])


@dataclass(frozen=True)
class Exported:
    """An export's file and, when it holds joints, the IK report of the joint trajectory."""

    file: TrajectoryFile
    report: IkReport | None = None


class Exports:
    """A skill's motion as task-space, joint or MCAP files; thread-safe.

    Args:
        skills: The skills service the motions come from.
    """

    def __init__(self, skills: Skills) -> None:
        self._skills = skills
        self._scenes: dict[str, Scene] = {}  # loaded once; only their models are read
        self._lock = threading.Lock()

    def motion(
        self,
        skill_id: int,
        rate: float,
        kind: MotionKind = "mean",
        seed: int = 0,
        weights: np.ndarray | None = None,
    ) -> Trajectory:
        """The skill's mean or sample (``kind``, drawn with ``seed``) at ``rate`` Hz (see the module);
        with (n_weights,) ``weights`` (a generalizer's mode, position skills), the skill run with them.

        Returns:
            The motion in ``mean`` with its ``velocity`` per second and the skill's ``std``.

        Raises:
            ConfigError: A bad rate, kind or seed. ConflictError: The skill is not fitted.
        """
        if kind not in MOTION_KINDS:
            raise ConfigError(f"kind must be one of {list(MOTION_KINDS)}, got {kind!r}")
        if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
            raise ConfigError(f"seed must be an integer >= 0, got {seed!r}")
        view = self._skills.get(skill_id)
        if view.duration is None:
            raise ConflictError(f"skill {skill_id} ({view.name!r}) is not fitted yet; fit it first")
        times = export_times(view.duration, rate)
        phases = np.clip(1.0 - times / view.duration, 0.0, 1.0)
        times.setflags(write=False)
        if kind == "mean" and weights is None:
            return replace(self._skills.motion(skill_id, phases), time=times)  # the exact times
        drawn = self._skills.motion(skill_id, phases, seed)
        if weights is not None:  # a generalized mode: the skill's mean for the given weights
            run = self._skills.mean_for_weights(skill_id, np.asarray(weights, dtype=float)[None], phases)[0]
            velocity = finite_velocity(drawn.kind, times, run)
            run.setflags(write=False)
            velocity.setflags(write=False)
            return replace(drawn, time=times, mean=run, velocity=velocity, samples=drawn.samples[:0])
        sample = drawn.samples[0]
        velocity = finite_velocity(drawn.kind, times, sample)
        velocity.setflags(write=False)
        return replace(drawn, time=times, mean=sample, velocity=velocity, samples=drawn.samples[:0])

    def joints(self, skill_id: int, rate: float, kind: MotionKind = "mean", seed: int = 0) -> JointTrajectory:
        """The joint trajectory of the skill's arm for :meth:`motion` (IK within the joints' limits).

        Raises:
            ConflictError: The skill is not a taskspace one, has no arm, or is not fitted.
        """
        view = self._skills.get(skill_id)
        self._arm(view)
        return self._solve(view, self.motion(skill_id, rate, kind, seed))

    def reach(self, skill_id: int, scene: str, arm: str, rate: float = REACH_RATE) -> IkReport:
        """How well ``arm`` of ``scene`` reaches the skill's mean (at ``rate`` Hz): the IK report
        of playing it there, in the world frame it was taught in.

        Raises:
            ConflictError: A position skill, or one not fitted.
        """
        view = self._skills.get(skill_id)
        self._arm(view)
        return self._solve(view, self.motion(skill_id, rate), scene, arm).report

    def export(
        self, skill_id: int, fmt: ExportFormat, rate: float, kind: MotionKind = "mean", seed: int = 0
    ) -> Exported:
        """The skill's motion as a ``fmt`` file (one of :data:`EXPORT_FORMATS`); see
        :meth:`export_mode` for a generalizer's mode.

        Raises:
            ConfigError: A bad format, rate, kind or seed.
            ConflictError: Joints or MCAP of a position skill (no hand poses), an unfitted
                skill, or MCAP without its packages installed.
        """
        if fmt not in EXPORT_FORMATS:
            raise ConfigError(f"format must be one of {list(EXPORT_FORMATS)}, got {fmt!r}")
        view = self._skills.get(skill_id)
        label = "mean" if kind == "mean" else f"sample {seed}"
        if fmt in TRAJECTORY_FORMATS:
            motion = self.motion(skill_id, rate, kind, seed)
            return Exported(encode_trajectory(motion, view.name, cast(TrajectoryFormat, fmt), label))
        if fmt in JOINT_FORMATS:
            joints = self.joints(skill_id, rate, kind, seed)
            return Exported(encode_joints(joints, view.name, label, cast(JointFormat, fmt)), joints.report)
        motion = self.motion(skill_id, rate, kind, seed)
        joints = self._solve(view, motion)
        return Exported(encode_trajectory_mcap(motion, view.name, label, joints), joints.report)

    def export_mode(
        self, skill_id: int, weights: np.ndarray, fmt: ExportFormat, rate: float, label: str
    ) -> Exported:
        """A generalized mode of a position skill, the skill run with (n_weights,) ``weights``, as a
        task-space-format ``fmt`` file (csv, npz, json) at ``rate`` Hz, labelled ``label``.

        Raises:
            ConfigError: A bad format or rate. ConflictError: A format of hand poses or joints
                (a generalizer's skill is a position skill), or an unfitted skill.
        """
        if fmt not in TRAJECTORY_FORMATS:
            raise ConflictError(
                f"a generalized mode is a position skill's motion: its formats are {list(TRAJECTORY_FORMATS)}, "
                f"got {fmt!r}"
            )
        view = self._skills.get(skill_id)
        motion = self.motion(skill_id, rate, weights=weights)
        return Exported(encode_trajectory(motion, view.name, cast(TrajectoryFormat, fmt), label))

    def _solve(
        self, view: SkillView, motion: Trajectory, scene: str | None = None, arm: str | None = None
    ) -> JointTrajectory:
        """IK of ``motion``'s poses for ``arm`` of ``scene`` (default: the skill's own robot and arm)."""
        robot_arm = arm or self._arm(view)
        return solve_joint_trajectory(
            self._scene(scene or view.scene), robot_arm, motion.mean, motion.time, motion.phase
        )

    @staticmethod
    def _arm(view: SkillView) -> str:
        """The arm that plays ``view``'s skill (ConflictError for a position skill: no hand poses)."""
        if view.kind != "taskspace":
            raise ConflictError(
                f"skill {view.name!r} is a {view.kind} skill: its values are not hand poses, so it has no "
                "joint trajectory"
            )
        if view.arm is None:
            raise ConflictError(
                f"skill {view.name!r} has no arm to export joints for: set its scene and arm first "
                f"(PATCH /api/skills/{view.id})"
            )
        return view.arm

    def _scene(self, name: str | None) -> Scene:
        """The scene ``name`` (None: :data:`DEFAULT_SCENE`), loaded on first use."""
        name = name or DEFAULT_SCENE
        with self._lock:
            scene = self._scenes.get(name)
            if scene is None:
                scene = self._scenes[name] = Scene.load(name)
        return scene
