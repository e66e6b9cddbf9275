"""The skill runner: a :class:`~app.sim.loop.Controller` playing a task-space skill.

A :class:`SkillRunner` commands one arm through a :class:`~app.sim.controller.TaskSpaceController`
at every :meth:`SkillRunner.tick` of the :class:`~app.sim.loop.SimulationLoop` that steps it.
Its commands (:meth:`~SkillRunner.play`, :meth:`~SkillRunner.pause`, :meth:`~SkillRunner.hold`,
:meth:`~SkillRunner.correct`, :meth:`~SkillRunner.accept`, :meth:`~SkillRunner.resume`,
:meth:`~SkillRunner.seek`, :meth:`~SkillRunner.set_speed`, :meth:`~SkillRunner.add_via_point`,
:meth:`~SkillRunner.set_skill`, :meth:`~SkillRunner.reset`) are typed methods, not thread-safe
themselves: another thread runs them through ``loop.call(...)``, between two ticks.

States: "idle" (before play), "playing", "paused" (phase frozen, the hand held on the skill's
pose at that phase), "holding" (stop-and-hold: the hand held where it was, then following
:meth:`SkillRunner.correct`), "finished" (goal held) and "reset" (after a reset to home).
While playing, the phase advances ``speed`` times faster than nominal, slowed by phase stopping
(eq. 2.26) when ``alpha_error`` > 0. Per tick the skill's mean pose and velocity come from a
:class:`~app.sim.skill_table.SkillTable` (the skill sampled once on a fine phase grid), not
from the general VMP evaluation.

In a scene with a "grasp" weld on the arm's hand (:class:`~app.sim.grasp.Grasp`: a weld, not a
simulated gripper), the object the hand touches is welded to it when the skill starts from
x = 1 and let go when the phase reaches 0.
"""

from __future__ import annotations

import mujoco
import numpy as np
import numpy.typing as npt

from app.sim.controller import TaskSpaceController, site_pose
from app.sim.grasp import Grasp
from app.sim.loop import ControllerStatus, frozen
from app.sim.scene import Scene
from app.sim.skill_table import SkillTable
from vmp import quaternion as quat
from vmp._validate import phases, positive, vector
from vmp.exceptions import ViaPointError
from vmp.phase import LinearPhase
from vmp.taskspace import PoseViaPoint, TaskSpaceVMP

#: Runner states, in the order a skill usually goes through them.
RUNNER_STATES = ("idle", "playing", "paused", "holding", "finished", "reset")
#: States in which the skill was stopped and may continue.
STOPPED_STATES = ("paused", "holding")


def can_resume(state: str, phase: float) -> bool:
    """Whether a runner in ``state`` at ``phase`` was stopped mid-motion (so Resume continues it)."""
    return state in STOPPED_STATES and 0.0 < phase < 1.0


class SkillRunner:
    """Plays ``skill`` with ``arm`` in ``scene`` (a :class:`~app.sim.loop.Controller`).

    Args:
        scene: Loaded scene (its ``data`` is stepped in place).
        skill: Task-space skill in the world frame, or None to hold the hand until
            :meth:`set_skill`; :meth:`accept` and :meth:`add_via_point` change it.
        arm: Arm that plays the skill (None: ``right`` if the robot has one, else its first arm).
        control_dt: Control period in [s] (rounded to whole MuJoCo steps).
        alpha_error: Phase-stopping gain [1/m] on the hand position error (0 disables it).
    """

    def __init__(
        self,
        scene: Scene,
        skill: TaskSpaceVMP | None,
        arm: str | None = None,
        control_dt: float = 0.01,
        alpha_error: float = 0.0,
    ) -> None:
        arm = arm or ("right" if "right" in scene.arms else next(iter(scene.arms)))
        scene.arm(arm)  # SceneError for an unknown arm
        self.scene, self.arm = scene, arm
        self.substeps = max(1, round(positive("control_dt", control_dt) / scene.model.opt.timestep))
        self.control_dt = self.substeps * scene.model.opt.timestep
        self.alpha_error = positive("alpha_error", alpha_error, allow_zero=True)
        self.controller = TaskSpaceController(scene, (arm,), ik_dt=self.control_dt)
        self._grasp = Grasp.of(scene, arm)
        self._x, self._speed, self._rate_scale, self._state = 1.0, 1.0, 0.0, "idle"
        self._held = site_pose(scene, arm)
        self._target: np.ndarray | None = None  # the pose commanded at the last tick
        self.skill: TaskSpaceVMP | None = None
        self._table: SkillTable | None = None
        self.set_skill(skill)

    # ------------------------------------------------------------------ commands
    def set_skill(self, skill: TaskSpaceVMP | None, arm: str | None = None, keep_phase: bool = False) -> None:
        """Play ``skill`` (None: hold the hand) with ``arm`` (default: the current arm).

        With ``keep_phase`` the phase and the state are kept (a re-planned version of the same
        skill); otherwise the phase returns to 1 and the state to "idle" (the hand holds where it
        is without a skill, else moving to the skill's start pose) until :meth:`play`.

        Raises:
            SceneError: ``arm`` is not an arm of the scene.
        """
        if arm is not None and arm != self.arm:
            self.scene.arm(arm)
            self.arm = arm
            self.controller = TaskSpaceController(self.scene, (arm,), ik_dt=self.control_dt)
            self._grasp = Grasp.of(self.scene, arm)
            self._held, self._state = site_pose(self.scene, arm), "idle"
        self.skill = skill
        self._table = None if skill is None else SkillTable(skill)
        if skill is None or not keep_phase:
            self._held, self._x, self._state = site_pose(self.scene, self.arm), 1.0, "idle"

    def play(self) -> None:
        """Start or continue playing from the current phase (from x = 1 once at the goal).

        Raises:
            RuntimeError: There is no skill to play.
        """
        if self.skill is None:
            raise RuntimeError("there is no skill to play: select one first")
        if self._x == 0.0:
            self._x = 1.0
        if self._x == 1.0 and self._grasp is not None:
            self._grasp.attach()
        self._state = "playing"

    def resume(self) -> None:
        """Continue playing a skill stopped mid-motion (:func:`can_resume`).

        Raises:
            RuntimeError: There is no skill, or it was not stopped mid-motion (naming the state).
        """
        if self.skill is None:
            raise RuntimeError("there is no skill to resume: select one first")
        if not can_resume(self._state, self._x):
            raise RuntimeError(
                f"resume needs a skill stopped mid-motion (paused or holding, 0 < phase < 1); "
                f"it is {self._state!r} at phase {self._x:.3f}: press Play to play it from the start"
            )
        self._state = "playing"

    def pause(self) -> None:
        """Freeze the phase; the hand holds the skill's pose at the current phase."""
        self._state = "paused"

    def hold(self) -> None:
        """Stop and hold: freeze the phase and hold the hand where it is now."""
        self._held, self._state = site_pose(self.scene, self.arm), "holding"

    def seek(self, x: float) -> None:
        """Jump to phase ``x`` in [0, 1]; the state is kept."""
        self._x = float(phases("x", x)[0])

    def set_speed(self, factor: float) -> None:
        """Temporal factor: the phase runs ``factor`` (> 0) times faster than nominal."""
        self._speed = positive("speed factor", factor)

    def correct(self, position: npt.ArrayLike, quaternion: npt.ArrayLike) -> None:
        """Hold (if not holding yet) and make the hand follow this pose (position m, wxyz)."""
        pose = np.concatenate(
            [vector("position", position, 3), quat.normalize(vector("quaternion", quaternion, 4))]
        )
        self._held, self._state = pose, "holding"

    def accept(self) -> PoseViaPoint:
        """While holding, add the measured hand pose as a via-point at the current phase.

        Returns:
            The via-point added (the rest of the skill is re-planned through it).

        Raises:
            RuntimeError: The runner is not holding.
            ViaPointError: The skill cannot take the via-point.
        """
        if self._state != "holding" or self.skill is None:
            raise RuntimeError(f"accept() needs the runner to be holding a skill, it is {self._state!r}")
        pose = site_pose(self.scene, self.arm)
        point = PoseViaPoint(self._x, position=pose[:3], orientation=quat.normalize(pose[3:]))
        self.skill.add_via_point(point)
        self._table = SkillTable(self.skill)
        return point

    def add_via_point(self, point: PoseViaPoint) -> None:
        """Online via-point ahead of the current phase (sec. 3.3.4).

        The skill re-plans from the measured hand position and velocity (no jump,
        :meth:`vmp.taskspace.TaskSpaceVMP.replan`).

        Raises:
            ViaPointError: ``point.x`` is not ahead of the current phase, or it cannot be met.
        """
        if self.skill is None:
            raise ViaPointError("there is no skill to add an online via-point to")
        if point.x >= self._x:
            raise ViaPointError(f"an online via-point must lie ahead of x={self._x}, got x={point.x}")
        velocity, scene, site = np.zeros(6), self.scene, mujoco.mjtObj.mjOBJ_SITE
        if self._state == "playing" and self._rate_scale > 0.0:
            mujoco.mj_objectVelocity(scene.model, scene.data, site, scene.arm(self.arm).site, velocity, 0)
            velocity /= self._rate_scale  # in nominal time, the VMP's own time scale
        self.skill.replan(self._x, site_pose(self.scene, self.arm)[:3], velocity[3:], [point])
        self._table = SkillTable(self.skill)

    def reset(self) -> None:
        """Reset the sim to the home keyframe and the phase to 1 (state "reset")."""
        self.scene.reset_home()
        self._x, self._state, self._held = 1.0, "reset", site_pose(self.scene, self.arm)

    def hand_pose(self) -> np.ndarray:
        """(7,) measured pose of the arm's end-effector site [x, y, z in m, qw, qx, qy, qz]."""
        return site_pose(self.scene, self.arm)

    # ------------------------------------------------------------------ outputs
    @property
    def state(self) -> str:
        """Current state name (one of :data:`RUNNER_STATES`)."""
        return self._state

    @property
    def phase(self) -> float:
        """Current phase x."""
        return self._x

    def status(self) -> ControllerStatus:
        """Phase, state and the pose commanded at the last tick; readout ``speed`` (the temporal factor)."""
        return ControllerStatus(
            phase=self._x, stage=self._state, readout={"speed": self._speed}, target_pose=self._target
        )

    # ------------------------------------------------------------------ loop
    def tick(self) -> None:
        """Command the hand (the skill at the current phase, or the held pose), step MuJoCo,
        advance the phase while playing."""
        target, twist, error = self._held, np.zeros(6), 0.0
        table = self._table
        if table is not None and self._state not in ("holding", "reset"):
            target = table.pose(self._x)
            if self._state == "playing":
                error = float(np.linalg.norm(site_pose(self.scene, self.arm)[:3] - target[:3]))
                self._rate_scale = self._speed / (1.0 + self.alpha_error * error)
                twist = table.velocity(self._x) * self._rate_scale
        self.controller.command({self.arm: (target[:3], target[3:])}, {self.arm: twist})
        self._target = frozen(target)
        mujoco.mj_step(self.scene.model, self.scene.data, self.substeps)
        if self._state == "playing" and table is not None:
            phase = LinearPhase(table.duration)
            self._x = phase.step(self._x, self.control_dt * self._speed, error, self.alpha_error)
            if self._x == 0.0:
                self._state = "finished"
                if self._grasp is not None:
                    self._grasp.release()
