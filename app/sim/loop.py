"""The one real-time simulation loop of the studio and the Protocol of what it steps.

A :class:`SimulationLoop` steps one :class:`Controller` (the skill runner, or a chapter-5 task)
every ``controller.control_dt`` seconds of simulated time: in its own thread paced to the wall
clock (:meth:`SimulationLoop.start`, ``realtime=True``) or flat out (``realtime=False``), or
synchronously without a thread (:meth:`SimulationLoop.run_for`, for tests and benchmarks).
Other threads act on the controller only through :meth:`SimulationLoop.call`: the closure runs
on the loop's thread between two ticks and its result or exception reaches the caller. The loop
also applies pushes (``data.xfrc_applied`` for a duration), owns the one health check (a
non-finite state, |qvel| above a bound or a controller exception resets the controller to home
with a :class:`RuntimeWarning` and counts the reset) and publishes a :class:`Snapshot` (read-only
arrays) at ``snapshot_hz``: the only way anything outside the loop reads the simulation.
"""

from __future__ import annotations

import logging
import threading
import time
import warnings
from collections import deque
from collections.abc import Callable, Mapping
from concurrent.futures import Future
from dataclasses import dataclass, field
from types import MappingProxyType
from typing import Protocol, TypeVar

import mujoco
import numpy as np
import numpy.typing as npt

from app.sim.controller import site_pose
from app.sim.scene import Scene, SceneError
from vmp._validate import positive, vector

logger = logging.getLogger(__name__)

T = TypeVar("T")

#: Strongest push [N] the loop accepts.
MAX_PUSH_FORCE = 200.0
#: Seconds a caller of :meth:`SimulationLoop.call` waits for the loop's thread.
CALL_TIMEOUT = 5.0


def frozen(array: npt.ArrayLike) -> np.ndarray:
    """A read-only float copy of ``array``."""
    copy = np.array(array, dtype=float)
    copy.setflags(write=False)
    return copy


@dataclass(frozen=True)
class ControllerStatus:
    """What a controller is doing, read by the loop after a tick.

    Attributes:
        phase: Phase of the controller's motion (skill and discrete tasks: x in [0, 1], 1 =
            start; periodic wiping: the stroke angle in [rad], growing).
        stage: What it does, e.g. "playing", "holding", "docked", "wiping", "compliant".
        leader_pose: (7,) pose [x, y, z in m, qw, qx, qy, qz] of a task's leader (docking
            target, board, leading hand), None for the skill runner.
        readout: Task figures by name (errors in [m] and [rad], forces in [N], stiffness
            factor, ...), finite floats; see each controller's docstring.
        target_pose: (7,) pose, same layout, the controller commanded its hand to at the last
            tick (the skill runner's planned pose), None for the chapter-5 tasks.
    """

    phase: float
    stage: str
    leader_pose: np.ndarray | None = None
    readout: Mapping[str, float] = field(default_factory=lambda: MappingProxyType({}))
    target_pose: np.ndarray | None = None


class Controller(Protocol):
    """What the loop steps: the skill runner and every chapter-5 task.

    Attributes:
        scene: The scene whose ``data`` the controller steps (in place).
        control_dt: Control period in [s], a whole number of MuJoCo steps.
    """

    scene: Scene
    control_dt: float

    def tick(self) -> None:
        """One control tick: command the actuators and step MuJoCo for ``control_dt``."""

    def reset(self) -> None:
        """Reset the scene to its home keyframe and the controller to its initial stage."""

    def status(self) -> ControllerStatus:
        """The controller's state after the last tick (cheap: called at the snapshot rate)."""


@dataclass(frozen=True)
class Snapshot:
    """The simulation as published by the loop (arrays are read-only copies).

    Attributes:
        time: Simulation time in [s].
        status: The controller's status.
        qpos: (nq,) joint positions.
        body_poses: (nbody, 7) world poses [x, y, z in m, qw, qx, qy, qz] of every body.
        hand_poses: Per arm, (7,) end-effector site pose, same layout.
        resets: Automatic resets to home so far.
        qvel: (nv,) joint velocities.
        sensordata: (nsensordata,) every sensor's reading (wrist forces [N], torques [N m]).
    """

    time: float
    status: ControllerStatus
    qpos: np.ndarray
    body_poses: np.ndarray
    hand_poses: Mapping[str, np.ndarray]
    resets: int
    qvel: np.ndarray
    sensordata: np.ndarray


SnapshotListener = Callable[[Snapshot], None]


@dataclass(frozen=True)
class _Push:
    body: int
    force: np.ndarray
    until: float


class SimulationLoop:
    """Steps ``controller``; :meth:`call`, :meth:`push`, :meth:`latest` and :meth:`subscribe`
    are thread-safe.

    Args:
        controller: What to step (it owns its scene's ``data``).
        realtime: Pace the thread to the wall clock (False: as fast as possible).
        snapshot_hz: Rate in [Hz] of the snapshots, in simulation time.
        max_qvel: Joint speed bound [rad/s or m/s]; a larger |qvel| counts as an explosion.
    """

    def __init__(
        self, controller: Controller, realtime: bool = True, snapshot_hz: float = 30.0, max_qvel: float = 1e3
    ) -> None:
        self.controller, self.realtime = controller, realtime
        self.snapshot_period = 1.0 / positive("snapshot_hz", snapshot_hz)
        self.max_qvel = positive("max_qvel", max_qvel)
        self._resets = 0
        self._lock = threading.Lock()
        self._commands: deque[tuple[Callable[[], object], Future[object]]] = deque()
        self._push: _Push | None = None
        self._listeners: list[SnapshotListener] = []
        self._latest: Snapshot | None = None
        self._clock = self._next_snapshot = 0.0
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None

    @property
    def scene(self) -> Scene:
        """The controller's scene."""
        return self.controller.scene

    @property
    def resets(self) -> int:
        """Automatic resets to home so far."""
        return self._resets

    @property
    def running(self) -> bool:
        """Whether the loop's thread runs."""
        return self._thread is not None

    # ------------------------------------------------------------------ commands
    def call(self, command: Callable[[], T]) -> T:
        """Run ``command()`` on the loop's thread before the next tick and return its result.

        Without a thread (or from the loop's own thread, e.g. a snapshot listener) it runs at
        once. An exception of ``command`` is raised here, in the caller's thread.

        Raises:
            TimeoutError: The loop did not run the command within :data:`CALL_TIMEOUT` s.
        """
        future: Future[T] | None = None
        with self._lock:  # the same lock as close(): a command is either queued before or run here
            thread = self._thread
            if thread is not None and threading.current_thread() is not thread:
                future = Future()
                self._commands.append((command, future))  # type: ignore[arg-type]
        if future is None:
            return command()
        return future.result(timeout=CALL_TIMEOUT)

    def push(self, body: str, force: npt.ArrayLike, duration: float) -> None:
        """Apply ``force`` (3,) in [N] (world frame) at ``body``'s centre of mass for ``duration`` [s].

        Raises:
            SceneError: No such body, or a force above :data:`MAX_PUSH_FORCE`.
        """
        model = self.scene.model
        body_id = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, body)
        if body_id < 0:
            raise SceneError(f"no body named {body!r} in the scene to push")
        force = vector("push force", force, 3)
        magnitude = float(np.linalg.norm(force))
        if magnitude > MAX_PUSH_FORCE:
            raise SceneError(f"a push of {magnitude:.0f} N is too strong; at most {MAX_PUSH_FORCE:.0f} N")
        duration = positive("push duration", duration)
        with self._lock:
            self._push = _Push(body_id, force, self._clock + duration)

    # ------------------------------------------------------------------ outputs
    def latest(self) -> Snapshot | None:
        """The most recent snapshot, or None before the first."""
        return self._latest

    def subscribe(self, listener: SnapshotListener) -> None:
        """Call ``listener(snapshot)`` from the loop's thread at ``snapshot_hz``; a failing
        listener is logged, never raised (a broken viewer must not stop the robot)."""
        with self._lock:
            self._listeners.append(listener)

    # ------------------------------------------------------------------ running
    def start(self) -> None:
        """Run the loop in a daemon thread."""
        if self._thread is not None:
            raise RuntimeError("the simulation loop is already running")
        self._stop.clear()
        self._thread = threading.Thread(target=self._run, name="SimulationLoop", daemon=True)
        self._thread.start()

    def close(self, timeout: float = 5.0) -> None:
        """Stop the thread (if running) and wait for it to end; commands queued meanwhile run
        here, once the thread is gone (their callers get their results)."""
        thread = self._thread
        if thread is None:
            return
        self._stop.set()
        thread.join(timeout)
        if thread.is_alive():
            raise RuntimeError(f"the simulation loop did not stop within {timeout} s")
        with self._lock:
            self._thread = None
        self._drain()

    def run_for(self, seconds: float) -> None:
        """Run synchronously for ``seconds`` of simulation time (whole ticks), without sleeping."""
        if self._thread is not None:
            raise RuntimeError("run_for() cannot run while the loop's thread is running")
        ticks = round(positive("seconds", seconds, allow_zero=True) / self.controller.control_dt)
        for _ in range(ticks):
            self._tick()

    def _run(self) -> None:
        dt = self.controller.control_dt
        deadline = time.perf_counter()
        while not self._stop.is_set():
            self._tick()
            deadline = max(deadline + dt, time.perf_counter() - dt)
            if self.realtime:
                self._stop.wait(max(0.0, deadline - time.perf_counter()))

    def _drain(self) -> None:
        while True:
            with self._lock:
                if not self._commands:
                    return
                command, future = self._commands.popleft()
            try:
                future.set_result(command())
            except Exception as error:  # reported to the caller waiting on the future
                future.set_exception(error)

    def _tick(self) -> None:
        self._drain()
        self._apply_push()
        self._check()
        try:
            self.controller.tick()
        except Exception as error:  # a failed tick must not end the thread: reset to home
            logger.exception("control tick failed")
            self._recover(f"control tick failed: {error!r}")
        self._check()
        self._clock += self.controller.control_dt
        if self._clock + 1e-9 >= self._next_snapshot:
            self._next_snapshot += self.snapshot_period
            self._publish()

    def _apply_push(self) -> None:
        with self._lock:
            push = self._push
            if push is not None and self._clock >= push.until:
                self._push = None
        if push is not None:
            self.scene.data.xfrc_applied[push.body, :3] = push.force if self._clock < push.until else 0.0

    def _check(self) -> None:
        """Resets to home if qpos or qvel is non-finite or |qvel| > max_qvel."""
        data = self.scene.data
        if np.all(np.isfinite(data.qpos)) and np.all(np.abs(data.qvel) <= self.max_qvel):
            return
        self._recover(f"non-finite or exploding state (max |qvel| = {np.max(np.abs(data.qvel)):.3g})")

    def _recover(self, reason: str) -> None:
        self.scene.data.xfrc_applied[:] = 0.0
        with self._lock:
            self._push = None
        self.controller.reset()
        self._resets += 1
        logger.warning("simulation reset to home: %s", reason)
        warnings.warn(f"simulation reset to home: {reason}", RuntimeWarning, stacklevel=2)

    def _publish(self) -> None:
        scene = self.scene
        data = scene.data
        snapshot = Snapshot(
            time=float(data.time),
            status=self.controller.status(),
            qpos=frozen(data.qpos),
            body_poses=frozen(np.hstack([data.xpos, data.xquat])),
            hand_poses=MappingProxyType({arm: frozen(site_pose(scene, arm)) for arm in scene.arms}),
            resets=self._resets,
            qvel=frozen(data.qvel),
            sensordata=frozen(data.sensordata),
        )
        self._latest = snapshot
        with self._lock:
            listeners = list(self._listeners)
        for listener in listeners:
            try:
                listener(snapshot)
            except Exception:
                logger.exception("snapshot listener %r failed", listener)
