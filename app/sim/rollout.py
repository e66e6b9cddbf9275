"""Headless rollouts of the hit-ball task (thesis fig. 4.8): the right hand hits the ball, it rolls.

A VMP over the hand's (x, y) runs from a fixed start 15 cm behind the ball to the ball's initial
centre in ``duration`` seconds, with the hand's height and orientation held. The orientation is
the arm's own at the start point (position-only IK from ``home``): fingers pointing forward and
11 degrees down, one finger above the other. The ball has the thesis's 5 cm radius, its centre
0.80 m high; at the hand height of 0.845 m the lower finger's front face spans the ball's centre
height, so the finger pushes the ball horizontally (it alone touches the ball), and the hand
stays above the table's 4 cm borders when a fast hit first swings back over the near border
(the quintic demonstrations swing back up to 31 cm; the servo's lag lets a few graze it by
under 2 mm for under 25 ms). (Fingers pointing down cannot reach the table: the arm ends 4-8 cm
short.) The ball then rolls, may bounce off the borders, and the rollout returns where it
stopped, i.e. where its speed fell below ``stop_speed`` or where it was after ``max_roll``. The
scene's rolling friction (1 mm) slows the ball by about 0.085 m/s^2, so the stops spread over
the table.

How the arm is driven (fast, and physical at the contact): before stepping, the whole hand path
is turned into joint positions by damped-least-squares IK on a kinematics-only copy of the model
(position error plus the orientation error weighted by :data:`ORIENTATION_WEIGHT`, warm-started
from tick to tick), and each control tick writes them into the arm's own position servos with a
velocity feed-forward, ``ctrl = q + (kv / kp) * dq/dt``, so the PD tracks position and velocity.
Hand, arm and ball are ordinary MuJoCo bodies at the scene's 2 ms step; the hit is a contact
between the hand's collision geoms and the ball. Each rollout starts with the arm at rest in the
IK solution of the start pose (set directly, no approach motion), so it is deterministic; it
takes about 0.2 s of CPU for up to 13.8 s of simulated time.

:func:`rollout_many` runs a batch on a backend of :mod:`app.batch` (this process, a local pool of
spawned processes, or Ray tasks); each worker process loads its own :class:`~app.sim.scene.Scene`
once and reuses it for every rollout it is handed.
"""

from __future__ import annotations

import threading
from collections.abc import Callable
from dataclasses import dataclass

import mujoco
import numpy as np
import numpy.typing as npt

from app.batch import Backend, current
from app.sim.scene import Scene
from vmp import VMP

#: Weight in [m/rad] of the orientation error against the position error in the IK.
ORIENTATION_WEIGHT = 0.3


@dataclass(frozen=True)
class HitBallSetup:
    """Geometry and timing of a hit-ball rollout.

    Attributes:
        hand_start: (x, y) in [m] of the hand site at the start of the motion (the palm then
            clears the table's near border, which ends at x = 0.35 m).
        height: Height in [m] of the hand site during the motion (table top at 0.75 m, ball
            centre at 0.80 m).
        duration: Duration in [s] of the hand motion.
        n_kernels: VMP kernels per dimension (the author's hit-ball TCP: 10).
        control_dt: Control period in [s] (rounded to whole MuJoCo steps).
        max_roll: Longest time in [s] the ball is simulated after the motion.
        stop_speed: Ball speed in [m/s] below which it counts as stopped.
        arm: Arm that hits.
    """

    hand_start: tuple[float, float] = (0.50, -0.25)
    height: float = 0.845
    duration: float = 1.8
    n_kernels: int = 10
    control_dt: float = 0.01
    max_roll: float = 12.0
    stop_speed: float = 0.005
    arm: str = "right"

    def vmp(self, ball: npt.ArrayLike) -> VMP:
        """The (x, y) VMP of the hand, from ``hand_start`` to the ball's centre ``ball`` (2,)."""
        vmp = VMP(2, n_kernels=self.n_kernels, elementary="linear", duration=self.duration)
        vmp.set_start(self.hand_start)
        vmp.set_goal(ball)
        return vmp


class HitBallSim:
    """One hit-ball scene, rolled out headlessly for one weight vector at a time.

    Attributes:
        ball_start: (2,) initial (x, y) in [m] of the ball, the goal of every hand path.
        ball_radius: Radius in [m] of the ball (the scene's ``ball_geom``).
        vmp: The hand's (x, y) VMP; its weights are what :meth:`rollout` takes.
        orientation: (3, 3) hand-site orientation held during the motion (world frame).

    Args:
        setup: Geometry and timing.
    """

    def __init__(self, setup: HitBallSetup = HitBallSetup()) -> None:
        self.setup = setup
        self.scene = Scene.load("hit_ball")
        model = self.scene.model
        self._kinematics = mujoco.MjData(model)
        self._indices = self.scene.arm(setup.arm)
        self._ball = model.jnt_qposadr[model.body("ball").jntadr[0]]
        self._ball_dof = model.jnt_dofadr[model.body("ball").jntadr[0]]
        self._limits = model.jnt_range[[int(model.dof_jntid[i]) for i in self._indices.qvel]]
        actuators = self._indices.actuators
        self._lead = -model.actuator_biasprm[actuators, 2] / model.actuator_gainprm[actuators, 0]
        self._substeps = max(1, round(setup.control_dt / model.opt.timestep))
        self.control_dt = self._substeps * model.opt.timestep
        self.ball_start = self.scene.data.qpos[self._ball : self._ball + 2].copy()
        self.ball_radius = float(model.geom("ball_geom").size[0])
        self.vmp = setup.vmp(self.ball_start)
        home = self.scene.data.qpos[self._indices.qpos].copy()
        start = np.array([*setup.hand_start, setup.height])
        free = self._ik(start[None], home, iterations=300, orientation=None)[0]
        self._kinematics.qpos[self._indices.qpos] = free
        mujoco.mj_kinematics(model, self._kinematics)
        self.orientation = self._kinematics.site_xmat[self._indices.site].reshape(3, 3).copy()
        self._q_start = self._ik(start[None], free, iterations=300, orientation=self.orientation)[0]
        n_ticks = round(setup.duration / self.control_dt)
        self._phases = np.linspace(1.0, 0.0, n_ticks + 1)

    def hand_path(self, weights: npt.ArrayLike) -> np.ndarray:
        """(n_ticks + 1, 2) desired hand (x, y) in [m] at the control ticks of the motion."""
        return self.vmp.mean_for_weights(np.asarray(weights, dtype=float)[None], self._phases)[0]

    def rollout(
        self,
        weights: npt.ArrayLike,
        on_frame: Callable[[float, np.ndarray], None] | None = None,
        frame_dt: float = 1.0 / 30.0,
    ) -> np.ndarray:
        """Plays one hand motion and returns the (x, y) in [m] where the ball stopped.

        Args:
            weights: (2 * n_kernels,) VMP weights, dimension-major.
            on_frame: Called with (time in s, (nbody, 7) body poses [x, y, z, qw, qx, qy, qz])
                every ``frame_dt`` of simulated time, e.g. to replay the rollout in a viewer.
            frame_dt: Period in [s] of ``on_frame``.
        """
        path = self.hand_path(weights)
        targets = np.column_stack([path, np.full(len(path), self.setup.height)])
        joints = self._ik(targets, self._q_start, iterations=5, orientation=self.orientation)
        feed_forward = self._lead * np.gradient(joints, self.control_dt, axis=0)
        feed_forward[-1] = 0.0  # the last target is then held while the ball rolls
        model, data, arm = self.scene.model, self.scene.data, self._indices
        self.scene.reset_home()
        data.qpos[arm.qpos] = self._q_start
        data.ctrl[arm.actuators] = self._q_start
        mujoco.mj_forward(model, data)
        next_frame = 0.0

        def step() -> None:
            nonlocal next_frame
            mujoco.mj_step(model, data, self._substeps)
            if on_frame is not None and data.time + 1e-9 >= next_frame:
                next_frame += frame_dt
                on_frame(float(data.time), np.hstack([data.xpos, data.xquat]))

        for q, dq in zip(joints, feed_forward, strict=True):
            data.ctrl[arm.actuators] = q + dq
            step()
        for _ in range(round(self.setup.max_roll / self.control_dt)):
            if np.linalg.norm(data.qvel[self._ball_dof : self._ball_dof + 3]) < self.setup.stop_speed:
                break
            step()
        return data.qpos[self._ball : self._ball + 2].copy()

    def _ik(
        self, targets: np.ndarray, q0: np.ndarray, iterations: int, orientation: np.ndarray | None
    ) -> np.ndarray:
        """Joint positions (n, n_joints) putting the hand site at ``targets`` (n, 3) in [m].

        Damped least squares on the site's position error and, unless ``orientation`` (3, 3) is
        None, its weighted orientation error; warm-started from the previous target's solution
        (the first from ``q0``), within the joint ranges.
        """
        model, data, arm = self.scene.model, self._kinematics, self._indices
        weight = 0.0 if orientation is None else ORIENTATION_WEIGHT
        jacp, jacr = np.empty((3, model.nv)), np.empty((3, model.nv))
        data.qpos[:] = model.key_qpos[self.scene.home_key]
        q = q0.copy()
        solutions = np.empty((len(targets), len(q0)))
        for k, target in enumerate(targets):
            for _ in range(iterations):
                data.qpos[arm.qpos] = q
                mujoco.mj_kinematics(model, data)
                mujoco.mj_comPos(model, data)
                current = data.site_xmat[arm.site].reshape(3, 3)
                rotation = (
                    np.zeros(3) if orientation is None else np.cross(current, orientation, axis=0).sum(1)
                )
                error = np.concatenate([target - data.site_xpos[arm.site], 0.5 * weight * rotation])
                if np.abs(error).max() < 1e-5:
                    break
                mujoco.mj_jacSite(model, data, jacp, jacr, arm.site)
                jacobian = np.vstack([jacp, weight * jacr])[:, arm.qvel]
                step = jacobian.T @ np.linalg.solve(jacobian @ jacobian.T + 1e-4 * np.eye(6), error)
                q = np.clip(q + step, self._limits[:, 0], self._limits[:, 1])
            solutions[k] = q
        return solutions


_LOCAL = threading.local()


def _rollout(setup: HitBallSetup, weights: np.ndarray) -> np.ndarray:
    """One rollout on this thread's simulation of ``setup`` (loaded on first use, then reused)."""
    sim: HitBallSim | None = getattr(_LOCAL, "sim", None)
    if sim is None or sim.setup != setup:
        sim = _LOCAL.sim = HitBallSim(setup)
    return sim.rollout(weights)


def rollout_many(
    weights_batch: npt.ArrayLike,
    setup: HitBallSetup = HitBallSetup(),
    workers: int = 1,
    progress: Callable[[int], None] | None = None,
    backend: Backend | None = None,
) -> np.ndarray:
    """Rolls out many hand motions; the result does not depend on ``backend`` or ``workers``.

    Args:
        weights_batch: (m, 2 * n_kernels) VMP weights.
        setup: Geometry and timing shared by all rollouts.
        workers: Local processes: 1 = in this process; more = that many spawned processes, each
            with its own scene. A Ray cluster uses all its CPUs instead.
        progress: Called with the number of rollouts just finished (1 each), e.g. a bar's advance.
        backend: Where the rollouts run; default :func:`app.batch.current` (the local pool
            unless the command line chose Ray).

    Returns:
        (m, 2) where each ball stopped, (x, y) in [m].
    """
    batch = np.atleast_2d(np.asarray(weights_batch, dtype=float))
    if workers < 1:
        raise ValueError(f"workers must be >= 1, got {workers}")
    stops = (backend or current()).map(_rollout, setup, list(batch), workers, progress)
    return np.array(stops, dtype=float).reshape(len(batch), 2)
