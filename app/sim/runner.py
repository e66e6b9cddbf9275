"""Real-time execution of a task-space skill with thread-safe playback, correction and re-planning.

A :class:`SkillRunner` steps MuJoCo and a :class:`~app.sim.controller.TaskSpaceController` every
``control_dt``, in its own thread (:meth:`SkillRunner.start`) or synchronously
(:meth:`SkillRunner.step_for`, no sleeping: fast and deterministic for tests). Commands from
any thread go through a lock-protected queue, take effect at the start of the next tick, and
return once they have (so a caller sees their effect at once).

States: "idle" (before play), "playing", "paused" (phase frozen, the hand held on the skill's
pose at that phase), "holding" (stop-and-hold: the hand held where it was, then following
:meth:`SkillRunner.correct`), "finished" (goal held) and "reset" (after a reset to home).
While playing, the phase advances ``speed`` times faster than nominal, slowed by phase stopping
(eq. 2.26) when ``alpha_error`` > 0. Non-finite or exploding states reset the sim to home.
"""

from __future__ import annotations

import logging
import threading
import time
import warnings
from collections import deque
from collections.abc import Callable, Mapping
from concurrent.futures import Future
from dataclasses import dataclass
from types import MappingProxyType
from typing import Any

import mujoco
import numpy as np
import numpy.typing as npt

from app.sim.controller import TaskSpaceController, site_pose
from app.sim.scene import Scene
from vmp import quaternion as quat
from vmp._validate import phases, positive, vector
from vmp.exceptions import ViaPointError
from vmp.phase import LinearPhase
from vmp.taskspace import PoseViaPoint, TaskSpaceVMP

logger = logging.getLogger(__name__)


@dataclass(frozen=True)
class Snapshot:
    """State published for viewers (arrays are read-only copies).

    Attributes:
        time: Simulation time in [s].
        phase: Skill phase x (1 = start, 0 = goal).
        state: Runner state name ("idle", "playing", "paused", "holding", "finished", "reset").
        qpos: (nq,) joint positions.
        body_poses: (nbody, 7) world poses [x, y, z in m, qw, qx, qy, qz] of every body.
        hand_poses: Per arm, (7,) end-effector site pose, same layout.
        contacts: Per active contact, (geom1 id, geom2 id, normal force in N).
    """

    time: float
    phase: float
    state: str
    qpos: np.ndarray
    body_poses: np.ndarray
    hand_poses: Mapping[str, np.ndarray]
    contacts: tuple[tuple[int, int, float], ...]


class Subscribers:
    """Snapshot callbacks, thread-safe; a failing callback is logged, never raised (a broken
    viewer must not stop the robot)."""

    def __init__(self) -> None:
        self._callbacks: list[Callable[[Snapshot], None]] = []
        self._lock = threading.Lock()

    def add(self, callback: Callable[[Snapshot], None]) -> None:
        """Call ``callback(snapshot)`` on every :meth:`publish`."""
        with self._lock:
            self._callbacks.append(callback)

    def publish(self, snapshot: Snapshot) -> None:
        """Hand ``snapshot`` to every callback, in the caller's thread."""
        with self._lock:
            callbacks = list(self._callbacks)
        for callback in callbacks:
            try:
                callback(snapshot)
            except Exception:
                logger.exception("snapshot subscriber %r failed", callback)


def _frozen(array: np.ndarray) -> np.ndarray:
    array = np.array(array, dtype=float)
    array.setflags(write=False)
    return array


class SkillRunner:
    """Plays ``skill`` with ``arm`` in ``scene``; every public method is thread-safe.

    Args:
        scene: Loaded scene (its ``data`` is stepped in place).
        skill: Task-space skill in the world frame, or None to hold the hand until
            :meth:`set_skill`; :meth:`accept` and :meth:`add_via_point` change it. While the
            thread runs, change it only through the runner.
        arm: Arm that plays the skill.
        control_dt: Control period in [s] (rounded to whole MuJoCo steps).
        realtime: Whether the thread paces ticks to the wall clock (else it runs flat out).
        snapshot_hz: Rate in [Hz] of the snapshots, in simulation time.
        alpha_error: Phase-stopping gain [1/m] on the hand position error (0 disables it).
        max_qvel: Joint speed bound [rad/s or m/s]; a larger |qvel| counts as an explosion.

    Attributes:
        resets: Number of automatic resets to home (explosions and failed ticks).
    """

    def __init__(
        self,
        scene: Scene,
        skill: TaskSpaceVMP | None,
        arm: str = "right",
        control_dt: float = 0.01,
        realtime: bool = True,
        snapshot_hz: float = 30.0,
        alpha_error: float = 0.0,
        max_qvel: float = 1e3,
    ) -> None:
        self.scene, self.skill, self.arm, self.realtime = scene, skill, arm, realtime
        self.substeps = max(1, round(positive("control_dt", control_dt) / scene.model.opt.timestep))
        self.control_dt = self.substeps * scene.model.opt.timestep
        self.snapshot_period = 1.0 / positive("snapshot_hz", snapshot_hz)
        self.alpha_error = positive("alpha_error", alpha_error, allow_zero=True)
        self.max_qvel = positive("max_qvel", max_qvel)
        self.controller = TaskSpaceController(scene, (arm,), ik_dt=self.control_dt)
        self.resets = 0
        self._x, self._speed, self._rate_scale, self._state = 1.0, 1.0, 0.0, "idle"
        self._held = site_pose(scene, arm)
        self._lock = threading.Lock()
        self._queue: deque[tuple[str, tuple[Any, ...], Future[Any]]] = deque()
        self._subscribers = Subscribers()
        self._latest: Snapshot | None = None
        self._clock = self._next_snapshot = 0.0
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None

    # ------------------------------------------------------------------ commands
    def set_skill(self, skill: TaskSpaceVMP | None, arm: str | None = None, keep_phase: bool = False) -> None:
        """Play ``skill`` (None: hold the hand) with ``arm`` (default: the current arm).

        With ``keep_phase`` the phase and the state are kept (a re-planned version of the same
        skill); otherwise the phase returns to 1 and the state to "idle" (the hand holds where it
        is without a skill, else moving to the skill's start pose) until :meth:`play`.
        """
        if arm is not None:
            self.scene.arm(arm)  # raises SceneError for an unknown arm
        self._wait(self._submit("set_skill", skill, arm, keep_phase))

    def play(self) -> None:
        """Start or continue playing from the current phase (from x = 1 once at the goal).

        Raises:
            RuntimeError: There is no skill to play.
        """
        self._wait(self._submit("play"))

    def pause(self) -> None:
        """Freeze the phase; the hand holds the skill's pose at the current phase."""
        self._wait(self._submit("set", {"_state": "paused"}))

    def hold(self) -> None:
        """Stop and hold: freeze the phase and hold the hand where it is now."""
        self._wait(self._submit("hold"))

    def resume(self) -> None:
        """Continue playing from the current phase after :meth:`pause` or :meth:`hold`."""
        self._wait(self._submit("play"))

    def seek(self, x: float) -> None:
        """Jump to phase ``x`` in [0, 1]; the state is kept."""
        self._wait(self._submit("set", {"_x": float(phases("x", x)[0])}))

    def set_speed(self, factor: float) -> None:
        """Temporal factor: the phase runs ``factor`` (> 0) times faster than nominal."""
        self._wait(self._submit("set", {"_speed": positive("speed factor", factor)}))

    def correct(self, position: npt.ArrayLike, quaternion: npt.ArrayLike) -> None:
        """Hold (if not holding yet) and make the hand follow this pose (position m, wxyz)."""
        pose = np.concatenate(
            [vector("position", position, 3), quat.normalize(vector("quaternion", quaternion, 4))]
        )
        self._wait(self._submit("correct", pose))

    def accept(self) -> PoseViaPoint:
        """While holding, add the measured hand pose as a via-point at the current phase.

        Returns:
            The via-point added (the rest of the skill is re-planned through it).

        Raises:
            RuntimeError: The runner is not holding.
            ViaPointError: The skill cannot take the via-point.
        """
        return self._wait(self._submit("accept"))

    def add_via_point(self, point: PoseViaPoint) -> None:
        """Online via-point ahead of the current phase (sec. 3.3.4).

        The position re-plans from the measured hand position and velocity (no jump); the
        orientation part, if any, is inserted into the orientation VMP.

        Raises:
            ViaPointError: ``point.x`` is not ahead of the current phase, or it cannot be met.
        """
        self._wait(self._submit("via_point", point))

    def reset(self) -> None:
        """Reset the sim to the home keyframe and the phase to 1 (state "reset")."""
        self._wait(self._submit("reset"))

    def hand_pose(self) -> np.ndarray:
        """(7,) measured pose of the arm's end-effector site [x, y, z in m, qw, qx, qy, qz]."""
        return self._wait(self._submit("hand_pose"))

    # ------------------------------------------------------------------ outputs
    @property
    def state(self) -> str:
        """Current state name."""
        return self._state

    @property
    def phase(self) -> float:
        """Current phase x."""
        return self._x

    def latest(self) -> Snapshot | None:
        """The most recent snapshot, or None before the first tick."""
        return self._latest

    def subscribe(self, callback: Callable[[Snapshot], None]) -> None:
        """Call ``callback(snapshot)`` from the stepping thread at ``snapshot_hz``."""
        self._subscribers.add(callback)

    # ------------------------------------------------------------------ running
    def start(self) -> None:
        """Run the loop in a daemon thread (paced to the wall clock if ``realtime``)."""
        if self._thread is not None:
            raise RuntimeError("the runner thread is already running")
        self._stop.clear()
        self._thread = threading.Thread(target=self._run, name="SkillRunner", daemon=True)
        self._thread.start()

    def close(self, timeout: float = 5.0) -> None:
        """Stop the thread (if running) and wait for it to end."""
        if self._thread is not None:
            self._stop.set()
            self._thread.join(timeout)
            self._thread = None

    def step_for(self, seconds: float) -> None:
        """Run the loop synchronously for ``seconds`` of simulation time, without sleeping."""
        if self._thread is not None:
            raise RuntimeError("step_for() cannot run while the runner thread is running")
        for _ in range(round(positive("seconds", seconds, allow_zero=True) / self.control_dt)):
            self._tick()

    def _run(self) -> None:
        deadline = time.perf_counter()
        while not self._stop.is_set():
            try:
                self._tick()
            except Exception as error:  # a failed tick must not end the thread: reset to home
                logger.exception("control tick failed")
                self._recover(f"control tick failed: {error!r}")
            deadline = max(deadline + self.control_dt, time.perf_counter() - self.control_dt)
            if self.realtime:
                self._stop.wait(max(0.0, deadline - time.perf_counter()))

    def _submit(self, name: str, *args: Any) -> Future[Any]:
        future: Future[Any] = Future()
        with self._lock:
            self._queue.append((name, args, future))
        return future

    def _wait(self, future: Future[Any]) -> Any:
        if self._thread is None or threading.current_thread() is self._thread:
            self._drain()  # no thread, or called from a subscriber on the stepping thread
        return future.result(timeout=5.0)

    def _drain(self) -> None:
        while True:
            with self._lock:
                if not self._queue:
                    return
                name, args, future = self._queue.popleft()
            try:
                future.set_result(getattr(self, f"_do_{name}")(*args))
            except Exception as error:  # reported to the caller that waits on the future
                future.set_exception(error)

    # ------------------------------------------------------------------ command handlers
    def _do_set_skill(self, skill: TaskSpaceVMP | None, arm: str | None, keep_phase: bool) -> None:
        if arm is not None and arm != self.arm:
            self.arm = arm
            self.controller = TaskSpaceController(self.scene, (arm,), ik_dt=self.control_dt)
            self._held, self._state = site_pose(self.scene, arm), "idle"
        self.skill = skill
        if skill is None or not keep_phase:
            self._held, self._x, self._state = site_pose(self.scene, self.arm), 1.0, "idle"

    def _do_hand_pose(self) -> np.ndarray:
        return site_pose(self.scene, self.arm)

    def _do_play(self) -> None:
        if self.skill is None:
            raise RuntimeError("there is no skill to play: select one first")
        if self._x == 0.0:
            self._x = 1.0
        self._state = "playing"

    def _do_hold(self) -> None:
        self._held, self._state = site_pose(self.scene, self.arm), "holding"

    def _do_set(self, values: dict[str, Any]) -> None:
        for name, value in values.items():
            setattr(self, name, value)

    def _do_correct(self, pose: np.ndarray) -> None:
        self._held, self._state = pose, "holding"

    def _do_accept(self) -> PoseViaPoint:
        if self._state != "holding" or self.skill is None:
            raise RuntimeError(f"accept() needs the runner to be holding a skill, it is {self._state!r}")
        pose = site_pose(self.scene, self.arm)
        point = PoseViaPoint(self._x, position=pose[:3], orientation=quat.normalize(pose[3:]))
        self.skill.add_via_point(point)
        return point

    def _do_via_point(self, point: PoseViaPoint) -> None:
        if self.skill is None:
            raise ViaPointError("there is no skill to add an online via-point to")
        if point.x >= self._x:
            raise ViaPointError(f"an online via-point must lie ahead of x={self._x}, got x={point.x}")
        velocity, scene, site = np.zeros(6), self.scene, mujoco.mjtObj.mjOBJ_SITE
        if self._state == "playing" and self._rate_scale > 0.0:
            mujoco.mj_objectVelocity(scene.model, scene.data, site, scene.arm(self.arm).site, velocity, 0)
            velocity /= self._rate_scale  # in nominal time, the VMP's own time scale
        self.skill.replan(self._x, site_pose(self.scene, self.arm)[:3], velocity[3:], [point])

    def _do_reset(self) -> None:
        self.scene.reset_home()
        self._x, self._state, self._held = 1.0, "reset", site_pose(self.scene, self.arm)

    # ------------------------------------------------------------------ loop
    def _tick(self) -> None:
        self._drain()
        self._check()
        target, twist, error = self._held, np.zeros(6), 0.0
        if self.skill is not None and self._state not in ("holding", "reset"):
            target = self.skill.mean([self._x])[0]
            if self._state == "playing":
                error = float(np.linalg.norm(site_pose(self.scene, self.arm)[:3] - target[:3]))
                self._rate_scale = self._speed / (1.0 + self.alpha_error * error)
                twist = self.skill.velocity([self._x])[0] * self._rate_scale
        self.controller.command({self.arm: (target[:3], target[3:])}, {self.arm: twist})
        mujoco.mj_step(self.scene.model, self.scene.data, self.substeps)
        if self._check() and self._state == "playing" and self.skill is not None:
            phase = LinearPhase(self.skill.duration)
            self._x = phase.step(self._x, self.control_dt * self._speed, error, self.alpha_error)
            if self._x == 0.0:
                self._state = "finished"
        self._clock += self.control_dt
        if self._clock + 1e-9 >= self._next_snapshot:
            self._next_snapshot += self.snapshot_period
            self._publish()

    def _check(self) -> bool:
        """Resets to home if qpos or qvel is non-finite or |qvel| > max_qvel; True if healthy."""
        data = self.scene.data
        if np.all(np.isfinite(data.qpos)) and np.all(np.abs(data.qvel) <= self.max_qvel):
            return True
        self._recover(f"non-finite or exploding state (max |qvel| = {np.max(np.abs(data.qvel)):.3g})")
        return False

    def _recover(self, reason: str) -> None:
        self._do_reset()
        self.resets += 1
        logger.warning("simulation reset to home: %s", reason)
        warnings.warn(f"simulation reset to home: {reason}", RuntimeWarning, stacklevel=2)

    def _publish(self) -> None:
        data, model = self.scene.data, self.scene.model
        contacts = []
        for i in range(data.ncon):
            force = np.empty(6)
            mujoco.mj_contactForce(model, data, i, force)
            contacts.append((int(data.contact[i].geom1), int(data.contact[i].geom2), float(force[0])))
        snapshot = Snapshot(
            time=float(data.time),
            phase=self._x,
            state=self._state,
            qpos=_frozen(data.qpos),
            body_poses=_frozen(np.hstack([data.xpos, data.xquat])),
            hand_poses=MappingProxyType(
                {arm: _frozen(site_pose(self.scene, arm)) for arm in self.scene.arms}
            ),
            contacts=tuple(contacts),
        )
        self._latest = snapshot
        self._subscribers.publish(snapshot)
