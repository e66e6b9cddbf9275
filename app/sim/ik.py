"""Differential IK of the hands with mink: the one setup of tasks, limits and frozen dofs.

:class:`HandIk` is the QP that the live controller solves once per control tick
(:class:`~app.sim.controller.TaskSpaceController`) and that the joint-trajectory export iterates
to convergence per pose (:func:`~app.sim.kinematics.solve_joint_trajectory`): a
:class:`mink.FrameTask` per controlled hand site, a :class:`mink.PostureTask` to the ``home``
keyframe (null-space bias), :class:`mink.ConfigurationLimit` (the joints' ranges) and a
:class:`mink.DofFreezingTask` holding every dof that is not one of the arms' joints (free joints
of loose objects, the head, an arm left out), so one configuration of the scene's own model
fits every scene. Only the controlled joints' limits enter the QP: a frozen dof has zero
velocity, and its limit could only contradict that.
"""

from __future__ import annotations

import copy
from collections.abc import Sequence

import mink
import mujoco
import numpy as np
import numpy.typing as npt

from app.sim.scene import Scene


class HandIk:
    """mink's configuration, tasks and limits for pose control of the hands of ``arms``.

    Args:
        scene: Loaded scene (its model; ``data.qpos`` is the first configuration).
        arms: Names of the controlled arms, e.g. ("right",) or ("left", "right").
        position_cost: Frame-task cost of the position error [1/m].
        orientation_cost: Frame-task cost of the orientation error [1/rad].
        posture_cost: Posture-task cost [1/rad] towards the home keyframe (null-space bias).
        damping: Levenberg-Marquardt damping of the QP (keeps steps bounded near singularities).
    """

    def __init__(
        self,
        scene: Scene,
        arms: Sequence[str],
        position_cost: float = 1.0,
        orientation_cost: float = 0.5,
        posture_cost: float = 1e-3,
        damping: float = 1e-4,
    ) -> None:
        model = scene.model
        self.arms = tuple(arms)
        self.damping = damping
        self.configuration = mink.Configuration(model, scene.data.qpos)
        self.frame_tasks = {
            arm: mink.FrameTask(scene.arm(arm).site, "site", position_cost, orientation_cost)
            for arm in self.arms
        }
        self.posture_task = mink.PostureTask(model, cost=posture_cost)
        self.posture_task.set_target(model.key_qpos[scene.home_key])
        controlled = {int(i) for arm in self.arms for i in scene.arm(arm).qvel}
        frozen = [i for i in range(model.nv) if i not in controlled]
        self.limits = [mink.ConfigurationLimit(_controlled_limits(model, controlled))]
        self.constraints = [mink.DofFreezingTask(model, frozen)] if frozen else []

    def set_targets(self, goals: npt.ArrayLike) -> None:
        """Frame targets of the hands: (len(arms), 7) poses in mink's SE3 layout [qw, qx, qy, qz,
        x, y, z] (unit quaternions, metres, world frame), in ``arms`` order."""
        for target, arm in zip(np.asarray(goals, dtype=float), self.arms, strict=True):
            self.frame_tasks[arm].set_target(mink.SE3(target))

    def velocity(self, dt: float) -> np.ndarray:
        """(nv,) joint velocity of one QP from the current configuration over ``dt`` [s]."""
        return mink.solve_ik(
            self.configuration,
            [*self.frame_tasks.values(), self.posture_task],
            dt,
            solver="daqp",
            damping=self.damping,
            limits=self.limits,
            constraints=self.constraints,
        )


def _controlled_limits(model: mujoco.MjModel, controlled: set[int]) -> mujoco.MjModel:
    """A copy of ``model`` whose only limited joints are those of the ``controlled`` dofs: a
    frozen dof has zero IK velocity, and its limit could only contradict that (a finger resting
    a little past its limit made the QP infeasible)."""
    limits = copy.copy(model)
    for joint in range(model.njnt):
        if int(model.jnt_dofadr[joint]) not in controlled:
            limits.jnt_limited[joint] = 0
    return limits
