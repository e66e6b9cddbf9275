"""The control tick shared by the leader-follower tasks of :mod:`app.sim.leader_follower`.

:class:`LeaderFollowerTask` is a :class:`~app.sim.loop.Controller`: each
:meth:`~LeaderFollowerTask.tick` applies the inputs set since the last tick, asks the task for
its desired hand poses (eq. 5.2 with the leader's current pose), solves one IK QP for all
controlled hands, steps MuJoCo and records a :class:`LeaderFollowerState`; the
:class:`~app.sim.loop.SimulationLoop` that steps it owns the thread and the health check. Also
here: pose checks and small pose helpers, and the :class:`PoseSmoother` that turns a dragged
leader's jumps into smooth motion.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from types import MappingProxyType
from typing import ClassVar

import mujoco
import numpy as np
import numpy.typing as npt

from app.sim.controller import TaskSpaceController, site_pose
from app.sim.grip import HandGrip
from app.sim.loop import ControllerStatus, frozen
from app.sim.scene import Scene
from vmp import quaternion as quat
from vmp._validate import positive, vector


# --------------------------------------------------------------------------- poses
def check_pose(name: str, value: npt.ArrayLike) -> np.ndarray:
    """``value`` as a (7,) pose with its quaternion normalised.

    Raises:
        ShapeError: Not 7 numbers.
        QuaternionError: The quaternion is not of unit norm within 1e-6.
        NonFiniteError: NaN or infinite entries.
    """
    pose = vector(name, value, 7)
    q = quat.check_unit(pose[3:], f"{name} orientation")
    return np.concatenate([pose[:3], quat.normalize(q)])


def quat_of(matrix: np.ndarray) -> np.ndarray:
    q = np.empty(4)
    mujoco.mju_mat2Quat(q, np.ascontiguousarray(matrix, dtype=float).ravel())
    return q


def pose_error(a: np.ndarray, b: np.ndarray) -> tuple[float, float]:
    """Distance [m] and rotation angle [rad] between poses a and b (7,)."""
    return float(np.linalg.norm(a[:3] - b[:3])), float(quat.geodesic_distance(a[3:], b[3:]))


def leader_twist(leader: np.ndarray, local_twist: np.ndarray) -> np.ndarray:
    """(6,) world twist of a follower moving with ``local_twist`` (6,) in a still leader's frame."""
    matrix = quat.to_matrix(leader[3:])
    return np.concatenate([matrix @ local_twist[:3], matrix @ local_twist[3:]])


class PoseSmoother:
    """Exponential smoothing of a pose input with rate limits (for user-dragged leaders).

    Each :meth:`update` moves the output towards the input by the fraction
    1 - exp(-dt / time_constant) of the remaining error, at most ``max_speed`` * dt in position
    and ``max_angular_speed`` * dt in angle, so a jump of the input becomes a smooth motion.

    Args:
        time_constant: Smoothing time constant in [s]; 0 passes the input through.
        max_speed: Speed limit of the output's position in [m/s].
        max_angular_speed: Angular speed limit of the output's orientation in [rad/s].
    """

    def __init__(self, time_constant: float, max_speed: float = 0.3, max_angular_speed: float = 1.5) -> None:
        self.time_constant = positive("smoothing time constant", time_constant, allow_zero=True)
        self.max_speed = positive("max_speed", max_speed)
        self.max_angular_speed = positive("max_angular_speed", max_angular_speed)
        self.pose = np.array([0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0])

    def reset(self, pose: np.ndarray) -> None:
        """Jump the output to ``pose`` (7,)."""
        self.pose = np.array(pose, dtype=float)

    def update(self, target: np.ndarray, dt: float) -> np.ndarray:
        """Advance the output by ``dt`` [s] towards ``target`` (7,); returns the new output (7,)."""
        if self.time_constant == 0.0:
            self.pose = np.array(target, dtype=float)
            return self.pose.copy()
        fraction = 1.0 - np.exp(-dt / self.time_constant)
        gap = target[:3] - self.pose[:3]
        distance = float(np.linalg.norm(gap))
        step = min(fraction * distance, self.max_speed * dt)
        position = self.pose[:3] + (gap * (step / distance) if distance > 0.0 else 0.0)
        angle = float(quat.geodesic_distance(self.pose[3:], target[3:]))
        turn = min(fraction * angle, self.max_angular_speed * dt)
        alpha = turn / angle if angle > 1e-12 else 1.0
        q = quat.normalize(quat.slerp(self.pose[3:], target[3:], alpha))
        self.pose = np.concatenate([position, q])
        return self.pose.copy()

    def settled(self, target: np.ndarray, position_tol: float = 1e-4, angle_tol: float = 1e-3) -> bool:
        """Whether the output is within the tolerances ([m], [rad]) of ``target`` (7,)."""
        distance, angle = pose_error(self.pose, target)
        return distance <= position_tol and angle <= angle_tol


# --------------------------------------------------------------------------- state
@dataclass(frozen=True)
class LeaderFollowerState:
    """Snapshot of a task after a control tick (arrays are read-only copies).

    Attributes:
        task: Task name ("docking", "wiping", "bimanual").
        time: Task time in [s] since the last (re)start.
        phase: Follower phase: x in [0, 1] (1 = start) for a discrete follower, the angle in
            [rad] (growing without end) for the periodic wiping pattern.
        stage: What the task is doing, e.g. "approaching", "docked", "wiping", "playing".
        leader_pose: (7,) the leader's pose the follower was mapped with (eq. 5.2).
        hand_poses: Per arm, (7,) measured end-effector site pose.
        targets: Per controlled arm, (7,) desired site pose at this instant.
        relative_position_error: [m] distance between the follower's measured and learned
            position in the leader's frame (docking: hand site in the smoothed target's frame;
            wiping: sponge centre in the board's frame; bimanual: right hand site in the
            measured left hand's frame).
        relative_orientation_error: [rad] the same for the orientation.
        details: Task-specific figures (see each task's docstring), JSON-ready floats.
    """

    task: str
    time: float
    phase: float
    stage: str
    leader_pose: np.ndarray
    hand_poses: Mapping[str, np.ndarray]
    targets: Mapping[str, np.ndarray]
    relative_position_error: float
    relative_orientation_error: float
    details: Mapping[str, float] = field(default_factory=dict)


@dataclass
class Desired:
    """What a task wants at one instant (built by the tasks' ``_desired``).

    Attributes:
        targets: Per controlled arm, (7,) desired site pose in the world.
        twists: Per controlled arm, (6,) feed-forward twist [m/s, rad/s] (world frame).
        local: The follower's learned pose (7,) or position (3,) in the leader's frame.
        phase: The follower's phase.
        stage: What the task is doing.
    """

    targets: dict[str, np.ndarray]
    twists: dict[str, np.ndarray]
    local: np.ndarray
    phase: float
    stage: str


# --------------------------------------------------------------------------- base
class LeaderFollowerTask:
    """Common tick of the leader-follower tasks (a :class:`~app.sim.loop.Controller`).

    Not thread-safe: another thread changes a running task through ``loop.call(...)``.

    Args:
        scene: Loaded scene; the task owns its ``data`` (resets it to home on construction).
        arms: Controlled arms (one IK QP for all of them).
        control_dt: Control period in [s], rounded to whole MuJoCo steps.
        lead: Preview time in [s]: the hands are commanded the learned motion this far ahead of
            the task time, which cancels most of the joint servos' lag (about 0.07 s for the
            humanoid's position actuators); the leader's own pose is never extrapolated.
    """

    name: ClassVar[str] = ""

    def __init__(self, scene: Scene, arms: Sequence[str], control_dt: float, lead: float) -> None:
        for arm in arms:
            scene.arm(arm)  # SceneError for an unknown arm
        self.scene = scene
        self.arms = tuple(arms)
        self.substeps = max(1, round(positive("control_dt", control_dt) / scene.model.opt.timestep))
        self.control_dt = self.substeps * scene.model.opt.timestep
        self.lead = positive("lead", lead, allow_zero=True)
        self.controller = TaskSpaceController(scene, self.arms, ik_dt=self.control_dt)
        self.grip = HandGrip(scene, scene.hand_body(self.arms[0]))
        self._time = 0.0
        self._state: LeaderFollowerState | None = None

    # ---------------------------------------------------------------- controller
    def tick(self) -> None:
        """One control tick: inputs, desired poses, one IK QP, MuJoCo for ``control_dt``."""
        self._inputs()
        desired = self._desired(self.lead)
        self.controller.command(
            {arm: (pose[:3], pose[3:]) for arm, pose in desired.targets.items()}, desired.twists
        )
        self.grip.apply()
        mujoco.mj_step(self.scene.model, self.scene.data, self.substeps)
        self._advance()
        self._publish()

    def state(self) -> LeaderFollowerState:
        """The task's state after the last tick (or the last reset)."""
        state = self._state
        assert state is not None
        return state

    def status(self) -> ControllerStatus:
        """Phase, stage, leader pose; readout ``relative_position_error`` [m],
        ``relative_orientation_error`` [rad] and the task's details."""
        state = self.state()
        readout = {
            "relative_position_error": state.relative_position_error,
            "relative_orientation_error": state.relative_orientation_error,
            **state.details,
        }
        return ControllerStatus(state.phase, state.stage, state.leader_pose, MappingProxyType(readout))

    @property
    def gripped_body(self) -> int:
        """Id of the body the push tool grips: the first arm's hand."""
        return self.grip.body

    def grab_hand(self, displacement: npt.ArrayLike) -> None:
        """Grip the first arm's hand with a person's hand ``displacement`` (3,) [m] from where the
        grip started (:class:`~app.sim.grip.HandGrip`), from the next tick on."""
        self.grip.hold(displacement)

    def release_hand(self) -> None:
        """Let go of the hand."""
        self.grip.release()

    def reset(self) -> None:
        """Reset the scene to the home keyframe and restart the task from there (time 0)."""
        self.grip.release()
        self.scene.reset_home()
        self._restart()
        self._publish()

    def restart(self) -> None:
        """Restart the task (time 0) from the current simulation state, without resetting it."""
        self._restart()
        self._publish()

    # ---------------------------------------------------------------- subclass hooks
    def _restart(self) -> None:
        raise NotImplementedError

    def _inputs(self) -> None:
        """Apply the inputs set since the last tick (once per tick, before the command)."""

    def _desired(self, ahead: float) -> Desired:
        """The desired poses ``ahead`` seconds after the current task time (servo-lag lead)."""
        raise NotImplementedError

    def _advance(self) -> None:
        """Advance the task's clock after a healthy physics step."""
        self._time += self.control_dt

    def _leader(self) -> np.ndarray:
        raise NotImplementedError

    def _measure(self, desired: Desired) -> tuple[float, float, dict[str, float]]:
        raise NotImplementedError

    def _publish(self) -> None:
        desired = self._desired(0.0)
        position_error, angle_error, details = self._measure(desired)
        self._state = LeaderFollowerState(
            task=self.name,
            time=self._time,
            phase=desired.phase,
            stage=desired.stage,
            leader_pose=frozen(self._leader()),
            hand_poses=MappingProxyType({arm: frozen(site_pose(self.scene, arm)) for arm in self.scene.arms}),
            targets=MappingProxyType({arm: frozen(pose) for arm, pose in desired.targets.items()}),
            relative_position_error=position_error,
            relative_orientation_error=angle_error,
            details=MappingProxyType(details),
        )
