"""A real-time thread stepping one task of chapter 5 (leader-follower or compliant wiping).

A task is any object with ``scene`` (a :class:`~app.sim.scene.Scene`), ``control_dt`` [s],
``step()`` (one control tick) and ``state()`` (its last state, a dataclass). The loop paces the
ticks to the wall clock, publishes :class:`~app.sim.runner.Snapshot`\\ s at ``snapshot_hz`` (so
the same viewers draw it as the skill runner), and applies pushes: an external force on a body
(``data.xfrc_applied``) for a while, written by the stepping thread itself before each tick.
"""

from __future__ import annotations

import dataclasses
import logging
import threading
import time
from collections.abc import Callable
from types import MappingProxyType
from typing import Any, Protocol

import mujoco
import numpy as np
import numpy.typing as npt

from app.sim.controller import site_pose
from app.sim.runner import Snapshot, Subscribers
from app.sim.scene import Scene, SceneError
from vmp._validate import positive, vector

logger = logging.getLogger(__name__)


class Task(Protocol):
    """What the loop needs of a task."""

    scene: Scene
    control_dt: float

    def step(self) -> Any: ...

    def state(self) -> Any: ...


def jsonable(value: Any) -> Any:
    """A task state (dataclass, arrays, mappings) as plain JSON-ready values."""
    if dataclasses.is_dataclass(value) and not isinstance(value, type):
        return {f.name: jsonable(getattr(value, f.name)) for f in dataclasses.fields(value)}
    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, (dict, MappingProxyType)):
        return {str(k): jsonable(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [jsonable(v) for v in value]
    if isinstance(value, (np.floating, np.integer)):
        return value.item()
    return value


class TaskLoop:
    """Steps ``task`` in its own thread; thread-safe.

    Args:
        task: The task (it owns its scene's ``data``).
        realtime: Pace ticks to the wall clock (False: as fast as possible).
        snapshot_hz: Rate in [Hz] of snapshots, in simulation time.
    """

    def __init__(self, task: Task, realtime: bool = True, snapshot_hz: float = 30.0) -> None:
        self.task, self.realtime = task, realtime
        self.snapshot_period = 1.0 / positive("snapshot_hz", snapshot_hz)
        self._subscribers = Subscribers()
        self._push: tuple[int, np.ndarray, float] | None = None
        self._lock = threading.Lock()
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None
        self._latest: Snapshot | None = None
        self._clock = self._next_snapshot = 0.0

    @property
    def scene(self) -> Scene:
        """The task's scene."""
        return self.task.scene

    def subscribe(self, callback: Callable[[Snapshot], None]) -> None:
        """Call ``callback(snapshot)`` from the loop's thread at ``snapshot_hz``."""
        self._subscribers.add(callback)

    def latest(self) -> Snapshot | None:
        """The last snapshot (None before the first)."""
        return self._latest

    def push(self, body: str, force: npt.ArrayLike, duration: float) -> None:
        """Apply ``force`` (3,) in [N] (world frame) at ``body``'s centre of mass for ``duration`` [s]."""
        model = self.scene.model
        body_id = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, body)
        if body_id < 0:
            raise SceneError(f"no body named {body!r} in the scene to push")
        force = vector("push force", force, 3)
        if np.linalg.norm(force) > 200.0:
            raise SceneError(f"a push of {np.linalg.norm(force):.0f} N is too strong; at most 200 N")
        with self._lock:
            self._push = (body_id, force, self._clock + positive("push duration", duration))

    def start(self) -> None:
        """Run the loop in a daemon thread."""
        self._stop.clear()
        self._thread = threading.Thread(target=self._run, name="TaskLoop", daemon=True)
        self._thread.start()

    def close(self, timeout: float = 5.0) -> None:
        """Stop the thread and wait for it."""
        self._stop.set()
        if self._thread is not None:
            self._thread.join(timeout)
            self._thread = None

    def _run(self) -> None:
        dt = self.task.control_dt
        deadline = time.perf_counter()
        while not self._stop.is_set():
            try:
                self._tick(dt)
            except Exception:  # a failing tick must not end the thread
                logger.exception("task tick failed")
            deadline = max(deadline + dt, time.perf_counter() - dt)
            if self.realtime:
                self._stop.wait(max(0.0, deadline - time.perf_counter()))

    def _tick(self, dt: float) -> None:
        data = self.scene.data
        with self._lock:
            push = self._push
        if push is not None:
            body_id, force, until = push
            data.xfrc_applied[body_id, :3] = force if self._clock < until else 0.0
            if self._clock >= until:
                with self._lock:
                    self._push = None
        self.task.step()
        self._clock += dt
        if self._clock + 1e-9 >= self._next_snapshot:
            self._next_snapshot += self.snapshot_period
            self._publish()

    def _publish(self) -> None:
        scene, data = self.scene, self.scene.data
        state = self.task.state()
        snapshot = Snapshot(
            time=float(data.time),
            phase=float(getattr(state, "phase", 0.0)),
            state=str(getattr(state, "stage", "running")),
            qpos=np.array(data.qpos),
            body_poses=np.hstack([data.xpos, data.xquat]),
            hand_poses=MappingProxyType({arm: site_pose(scene, arm) for arm in scene.arms}),
            contacts=(),
        )
        self._latest = snapshot
        self._subscribers.publish(snapshot)
