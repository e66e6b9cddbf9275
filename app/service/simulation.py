"""The live simulation: one MuJoCo scene and the runner that plays the active skill in it.

Selecting a skill of another scene loads that scene and a new runner. Every command goes
through the runner's command queue (never touching ``mjData`` from a route or a GUI callback).
While recording (teach by dragging), the hand's poses are collected at the snapshot rate.
"""

from __future__ import annotations

import logging
import threading
import warnings
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from app.errors import ConflictError, NotFoundError
from app.sim.compliant_task import CompliantWipingTask
from app.sim.leader_follower import BimanualTask, DockingTask, WipingTask
from app.sim.runner import SkillRunner, Snapshot
from app.sim.scene import Scene
from app.sim.task_loop import TaskLoop, jsonable
from vmp.taskspace import PoseViaPoint, TaskSpaceVMP

logger = logging.getLogger(__name__)

#: The chapter-5 tasks the live simulation can run instead of a skill, by name.
TASKS: dict[str, Any] = {
    "docking": DockingTask,
    "board-wiping": WipingTask,
    "bimanual": BimanualTask,
    "compliant-wiping": CompliantWipingTask,
}

#: Called with the new scene after a scene change (the 3D view rebuilds its nodes).
SceneListener = Callable[[Scene], None]


class Simulation:
    """Owns the scene and its :class:`~app.sim.runner.SkillRunner`; thread-safe.

    Args:
        scene: Scene name (``scenes/humanoid/scene_<name>.xml``) or a path to an MJCF file.
        realtime: Pace the runner to the wall clock (False: as fast as possible, for tests).
        snapshot_hz: Rate of the snapshots sent to viewers, in [Hz].
    """

    def __init__(self, scene: str | Path = "reach", realtime: bool = True, snapshot_hz: float = 30.0) -> None:
        self.realtime, self.snapshot_hz = realtime, snapshot_hz
        self.skill_id: int | None = None
        self._snapshot_listeners: list[Callable[[Snapshot], None]] = []
        self._scene_listeners: list[SceneListener] = []
        self._lock = threading.RLock()
        self._recording: list[tuple[float, np.ndarray]] | None = None
        self._last_state = "idle"
        self._state_listeners: list[Callable[[str, str], None]] = []
        self.scene_name = ""
        self.scene: Scene
        self.runner: SkillRunner
        self.task_loop: TaskLoop | None = None
        self.task_name: str | None = None
        self._load(scene)

    # ------------------------------------------------------------------ scene and skill
    def _load(self, scene: str | Path) -> None:
        loaded = Scene.load(scene)
        runner = SkillRunner(loaded, None, realtime=self.realtime, snapshot_hz=self.snapshot_hz)
        runner.subscribe(self._on_snapshot)
        old = getattr(self, "runner", None)
        if old is not None:
            old.close()
        self.scene, self.runner, self.scene_name = loaded, runner, str(scene)
        self.skill_id = None
        runner.start()
        for listener in list(self._scene_listeners):
            listener(loaded)

    def ensure_scene(self, scene: str | Path | None) -> None:
        """Load ``scene`` unless it is the current one (None keeps the current one); ends a task."""
        with self._lock:
            if self.task_loop is not None:
                self.stop_task()
            if scene is not None and str(scene) != self.scene_name:
                self._load(scene)

    def activate(
        self, skill_id: int | None, model: TaskSpaceVMP | None, arm: str | None, scene: str | None
    ) -> None:
        """Make ``model`` (a private copy) the skill the runner plays; phase back to 1."""
        with self._lock:
            self.ensure_scene(scene)
            self.runner.set_skill(model, arm)
            self.skill_id = skill_id

    def replan(self, skill_id: int, model: TaskSpaceVMP) -> None:
        """Give the runner the re-planned model of the active skill, keeping the phase."""
        with self._lock:
            if skill_id == self.skill_id:
                self.runner.set_skill(model, keep_phase=True)

    # ------------------------------------------------------------------ chapter-5 tasks
    def start_task(self, name: str) -> dict[str, Any]:
        """Stop the skill runner and run task ``name`` of :data:`TASKS` in its own scene."""
        if name not in TASKS:
            raise NotFoundError(f"unknown task {name!r}; known tasks: {sorted(TASKS)}")
        with self._lock:
            if self.task_loop is not None:
                self.stop_task()
            task_class = TASKS[name]
            task = task_class(Scene.load(task_class.scene_name))
            loop = TaskLoop(task, realtime=self.realtime, snapshot_hz=self.snapshot_hz)
            loop.subscribe(self._on_snapshot)
            self.runner.close()
            self.task_loop, self.task_name, self.skill_id = loop, name, None
            self.scene, self.scene_name = task.scene, task_class.scene_name
            loop.start()
            for listener in list(self._scene_listeners):
                listener(task.scene)
        return self.task_state()

    def stop_task(self) -> None:
        """End the running task and return to the skill runner (in the task's scene)."""
        with self._lock:
            loop = self._need_task()
            loop.close()
            self.task_loop, self.task_name = None, None
            self._load(self.scene_name)

    def task(self) -> Any:
        """The running task object (ConflictError if none)."""
        return self._need_task().task

    def set_leader_pose(self, pose: Any) -> None:
        """Move the running task's leader (docking target, board, left hand) to ``pose`` (7,)."""
        self.task().set_leader_pose(pose)

    def add_leader_via_point(self, point: PoseViaPoint) -> None:
        """A via-point on the running task's leader skill (bimanual carrying: the leader only)."""
        task = self.task()
        if not hasattr(task, "add_via_point"):
            raise ConflictError(f"the task {self.task_name!r} has no leader skill to add a via-point to")
        task.add_via_point(point)

    def push(self, body: str, force: Any, duration: float = 0.5) -> None:
        """Push ``body`` of the running task's scene with ``force`` (3,) [N] for ``duration`` [s]."""
        self._need_task().push(body, force, duration)

    def task_state(self) -> dict[str, Any]:
        """The running task's last state, JSON-ready."""
        return jsonable(self.task().state())

    def _need_task(self) -> TaskLoop:
        if self.task_loop is None:
            raise ConflictError(f"no task is running; start one of {sorted(TASKS)} first")
        return self.task_loop

    # ------------------------------------------------------------------ commands
    def play(self) -> None:
        """Play the active skill from the current phase."""
        self._need_skill()
        try:
            self._skill_runner().play()
        except RuntimeError as error:
            raise ConflictError(str(error)) from error

    def pause(self) -> None:
        """Freeze the phase (the hand holds the skill's pose)."""
        self._skill_runner().pause()

    def stop(self) -> None:
        """Stop and hold: freeze the phase and hold the hand where it is (ready to correct)."""
        self._skill_runner().hold()

    def resume(self) -> None:
        """Continue from the current phase."""
        self.play()

    def seek(self, phase: float) -> None:
        """Jump to ``phase`` in [0, 1]."""
        self._skill_runner().seek(phase)

    def set_speed(self, factor: float) -> None:
        """Temporal factor (> 0): 2 plays twice as fast."""
        self._skill_runner().set_speed(factor)

    def correct(self, position: Any, orientation: Any) -> None:
        """Hold and move the hand to this pose (position m, quaternion wxyz)."""
        self._skill_runner().correct(position, orientation)

    def reset(self) -> None:
        """Back to the home keyframe, phase 1."""
        self._skill_runner().reset()

    def hand_pose(self) -> np.ndarray:
        """(7,) measured hand pose of the active arm."""
        return self._skill_runner().hand_pose()

    def state(self) -> dict[str, Any]:
        """What the sim is doing now (JSON-ready)."""
        if self.task_loop is not None:
            return {
                "scene": self.scene_name,
                "skill_id": None,
                "task": self.task_name,
                "task_state": self.task_state(),
            }
        snapshot = self.runner.latest()
        return {
            "task": None,
            "scene": self.scene_name,
            "skill_id": self.skill_id,
            "arm": self.runner.arm,
            "state": self.runner.state,
            "phase": self.runner.phase,
            "time": None if snapshot is None else snapshot.time,
            "hand_pose": None if snapshot is None else snapshot.hand_poses[self.runner.arm].tolist(),
            "resets": self.runner.resets,
            "recording": self._recording is not None,
        }

    # ------------------------------------------------------------------ recording
    def start_recording(self) -> None:
        """Hold the hand and start collecting its poses (the user drags it with :meth:`correct`)."""
        with self._lock:
            if self._recording is not None:
                raise ConflictError("a recording is running already")
            self._skill_runner().hold()
            self._recording = []

    def stop_recording(self) -> tuple[np.ndarray, np.ndarray]:
        """Stop collecting; returns times (n,) from 0 in [s] and hand poses (n, 7)."""
        with self._lock:
            if self._recording is None:
                raise ConflictError("no recording is running; start one first")
            samples, self._recording = self._recording, None
        if len(samples) < 2:
            raise ConflictError(f"the recording has {len(samples)} samples; drag the hand for longer")
        times = np.array([t for t, _ in samples])
        return times - times[0], np.stack([pose for _, pose in samples])

    # ------------------------------------------------------------------ listeners
    def on_snapshot(self, listener: Callable[[Snapshot], None]) -> None:
        """Call ``listener(snapshot)`` at the snapshot rate (from the runner's thread)."""
        self._snapshot_listeners.append(listener)

    def on_scene(self, listener: SceneListener) -> None:
        """Call ``listener(scene)`` after a scene change."""
        self._scene_listeners.append(listener)

    def on_state(self, listener: Callable[[str, str], None]) -> None:
        """Call ``listener(old, new)`` when the runner's state changes (seen at the snapshot rate)."""
        self._state_listeners.append(listener)

    def remove_listener(self, listener: Callable[..., None]) -> None:
        """Stop calling a snapshot, scene or state listener."""
        for listeners in (self._snapshot_listeners, self._scene_listeners, self._state_listeners):
            if listener in listeners:
                listeners.remove(listener)

    def _on_snapshot(self, snapshot: Snapshot) -> None:
        recording = self._recording
        if recording is not None:
            recording.append((snapshot.time, np.array(snapshot.hand_poses[self.runner.arm])))
        if snapshot.state != self._last_state:
            old, self._last_state = self._last_state, snapshot.state
            for state_listener in list(self._state_listeners):
                state_listener(old, snapshot.state)
        for listener in list(self._snapshot_listeners):
            listener(snapshot)

    def _skill_runner(self) -> SkillRunner:
        """The skill runner; ConflictError while a chapter-5 task runs instead."""
        if self.task_loop is not None:
            raise ConflictError(
                f"the task {self.task_name!r} is running; stop it first (POST /api/sim/task/stop)"
            )
        return self.runner

    def _need_skill(self) -> None:
        self._skill_runner()
        if self.skill_id is None:
            raise ConflictError("no skill is active in the simulation; select a taskspace skill first")

    def close(self) -> None:
        """Stop the runner thread."""
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", RuntimeWarning)
            if self.task_loop is not None:
                self.task_loop.close()
            self.runner.close()
