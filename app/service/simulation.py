"""The live simulation: one MuJoCo scene, one loop, and the controller it steps.

A :class:`Simulation` owns one :class:`~app.sim.loop.SimulationLoop` stepping either the
:class:`~app.sim.runner.SkillRunner` (playing the active skill) or a chapter-5 task of
:data:`~app.sim.live_tasks.LIVE_TASKS`. Its typed methods (play, pause, stop, seek, correct,
push, leader pose, ...) are what REST routes and the 3D studio call; each runs on the loop's
thread through ``loop.call`` (never touching ``mjData`` from a route or a GUI callback), and
:meth:`Simulation.state` returns a frozen :class:`SimState`. Selecting a skill of another scene
loads that scene and a new loop. Runs of the skill (play until finished, stopped or reset) are
reported to a :class:`RunListener` and logged in a :class:`~app.service.run_log.RunLog` (the
last run's snapshots, for the execution log); while recording (teach by dragging), a
:class:`~app.sim.recording.Recorder` collects the hand's poses at the snapshot rate, and
stopping returns only the motion (:func:`~app.sim.recording.trim_idle`).
"""

from __future__ import annotations

import logging
import threading
import warnings
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from types import MappingProxyType
from typing import Literal, Protocol

import numpy as np
import numpy.typing as npt

from app.errors import ConflictError, NotFoundError
from app.service.run_log import RecordedRun, RunLog
from app.sim.live_tasks import (
    LIVE_TASK_NAMES,
    LIVE_TASKS,
    HandGrab,
    LeaderControl,
    LeaderRelease,
    LeaderViaPoints,
    LiveTaskName,
    task_scene,
)
from app.sim.loop import Controller, SimulationLoop, Snapshot, SnapshotListener
from app.sim.recording import Recorder, RecordingStatus, TrimmedRecording
from app.sim.runner import SkillRunner
from app.sim.scene import Scene
from vmp.taskspace import PoseViaPoint, TaskSpaceVMP

logger = logging.getLogger(__name__)

#: Called with the new scene after a scene change (the 3D view rebuilds its nodes).
SceneListener = Callable[[Scene], None]
#: Called with (old, new) when the controller's stage changes (seen at the snapshot rate).
StageListener = Callable[[str, str], None]
#: How a run of the skill ended.
RunOutcome = Literal["success", "failure", "stopped"]


class RunListener(Protocol):
    """Told when a run of the active skill starts and ends (the studio stores executions)."""

    def run_started(self, skill_id: int, scene: str) -> None:
        """Play or resume started a run of skill ``skill_id`` in ``scene``."""

    def run_ended(self, outcome: RunOutcome, resets: int) -> None:
        """The run ended: reached the goal, failed (an automatic reset) or was stopped."""


@dataclass(frozen=True)
class SimState:
    """What the simulation does now.

    Attributes:
        scene: Scene name.
        skill_id: The active skill (None while a task runs or before a selection).
        task: The chapter-5 task running instead of a skill, if any.
        arm: The skill runner's arm (None while a task runs).
        state: Stage of the controller (runner: "idle", "playing", "paused", "holding",
            "finished", "reset"; a task's own stages).
        phase: Phase of the controller's motion.
        time: Simulation time [s].
        hand_pose: (7,) the runner's measured hand pose (None while a task runs).
        leader_pose: (7,) a task's leader pose (None for the runner).
        readout: Figures of the controller (see each controller's ``status``).
        resets: Automatic resets to home of the current loop.
        recording: Whether a teach recording runs.
        out_of_reach: Where the active skill's motion is beyond its arm's reach (inverse
            kinematics of its mean: the phases and distances), or None when the arm reaches it.
    """

    scene: str
    skill_id: int | None
    task: LiveTaskName | None
    arm: str | None
    state: str
    phase: float
    time: float
    hand_pose: tuple[float, ...] | None
    leader_pose: tuple[float, ...] | None
    readout: Mapping[str, float] = field(default_factory=lambda: MappingProxyType({}))
    resets: int = 0
    recording: bool = False
    out_of_reach: str | None = None


class Simulation:
    """The live simulation service; thread-safe.

    Args:
        scene: Scene name (``scenes/humanoid/scene_<name>.xml``) or a path to an MJCF file.
        realtime: Pace the loop to the wall clock (False: as fast as possible, for tests).
        snapshot_hz: Rate of the snapshots sent to viewers, in [Hz].
    """

    def __init__(self, scene: str | Path = "reach", realtime: bool = True, snapshot_hz: float = 30.0) -> None:
        self.realtime, self.snapshot_hz = realtime, snapshot_hz
        self._lock = threading.RLock()
        self._snapshot_listeners: list[SnapshotListener] = []
        self._scene_listeners: list[SceneListener] = []
        self._stage_listeners: list[StageListener] = []
        self._run_listener: RunListener | None = None
        self._recording: Recorder | None = None
        self._run_log = RunLog()
        self._last_stage, self._last_resets, self._running = "idle", 0, False
        self._run_lock = threading.Lock()
        self._skill_id: int | None = None
        self._unplayable: str | None = None
        self._out_of_reach: str | None = None
        self._task: LiveTaskName | None = None
        self._scene_name = ""
        self._runner: SkillRunner | None = None
        self._loop: SimulationLoop | None = None
        self._load_runner(Scene.load(scene), str(scene))

    # ------------------------------------------------------------------ reading
    @property
    def scene_name(self) -> str:
        """Name (or path) of the loaded scene."""
        return self._scene_name

    @property
    def scene(self) -> Scene:
        """The loaded scene: its model is safe to read from any thread, its ``data`` is not
        (read :meth:`latest` snapshots instead)."""
        return self._need_loop().scene

    @property
    def skill_id(self) -> int | None:
        """The active skill, if any."""
        return self._skill_id

    @property
    def task_name(self) -> LiveTaskName | None:
        """The running chapter-5 task, if any."""
        return self._task

    @property
    def playable(self) -> bool:
        """Whether the skill runner has an active skill it can play."""
        return self._runner is not None and self._skill_id is not None and self._unplayable is None

    @property
    def recording(self) -> bool:
        """Whether a teach recording runs."""
        return self._recording is not None

    def latest(self) -> Snapshot | None:
        """The loop's most recent snapshot."""
        return self._need_loop().latest()

    def last_run(self) -> RecordedRun:
        """What the simulation did during the running or last run of a skill (at the snapshot rate).

        Raises:
            ConflictError: No skill has been played yet.
        """
        run = self._run_log.last()
        if run is None:
            raise ConflictError("no run of a skill has been recorded yet: play a skill first")
        return run

    def state(self) -> SimState:
        """What the simulation does now (read on the loop's thread: consistent with the last command)."""
        loop = self._need_loop()
        runner = self._runner

        def read() -> SimState:
            status = loop.controller.status()
            data = loop.scene.data
            hand = None if runner is None else tuple(float(v) for v in runner.hand_pose())
            leader = None if status.leader_pose is None else tuple(float(v) for v in status.leader_pose)
            return SimState(
                scene=self._scene_name,
                skill_id=self._skill_id,
                task=self._task,
                arm=None if runner is None else runner.arm,
                state=status.stage,
                phase=float(status.phase),
                time=float(data.time),
                hand_pose=hand,
                leader_pose=leader,
                readout=MappingProxyType(dict(status.readout)),
                resets=loop.resets,
                recording=self._recording is not None,
                out_of_reach=self._out_of_reach,
            )

        return loop.call(read)

    # ------------------------------------------------------------------ scene and skill
    def _swap(self, controller: Controller, name: str) -> None:
        old = self._loop
        if old is not None:
            old.close()
        loop = SimulationLoop(controller, realtime=self.realtime, snapshot_hz=self.snapshot_hz)
        loop.subscribe(self._on_snapshot)
        self._loop, self._scene_name = loop, name
        self._last_stage, self._last_resets = controller.status().stage, 0
        loop.start()
        for listener in list(self._scene_listeners):
            listener(controller.scene)

    def _load_runner(self, scene: Scene, name: str) -> None:
        self._runner, self._task, self._skill_id, self._unplayable = (
            SkillRunner(scene, None),
            None,
            None,
            None,
        )
        self._swap(self._runner, name)
        self._out_of_reach = None

    def ensure_scene(self, scene: str | Path | None) -> None:
        """Load ``scene`` unless it is the current one (None keeps it); ends a running task."""
        with self._lock:
            if self._task is not None:
                self.stop_task()
            if scene is not None and str(scene) != self._scene_name:
                self._end_run("stopped")
                self._load_runner(Scene.load(scene), str(scene))

    def activate(
        self,
        skill_id: int | None,
        model: TaskSpaceVMP | None,
        arm: str | None = None,
        scene: str | None = None,
        unplayable: str | None = None,
        out_of_reach: str | None = None,
    ) -> None:
        """Make ``model`` (a private copy) the skill the runner plays; phase back to 1.

        Args:
            skill_id: The skill's id (None: no active skill).
            model: Its task-space model, or None (the hand holds).
            arm: Arm that plays it (None keeps the current arm).
            scene: Its scene (None keeps the current one).
            unplayable: Why the skill cannot be played here (the message of play's 409).
            out_of_reach: Where its motion is beyond the arm's reach (shown in the state).
        """
        with self._lock:
            self._discard_recording()
            self.ensure_scene(scene)
            self._end_run("stopped")
            runner = self._skill_runner()
            self._need_loop().call(lambda: runner.set_skill(model, arm))
            self._skill_id, self._unplayable, self._out_of_reach = skill_id, unplayable, out_of_reach

    def replan(self, skill_id: int, model: TaskSpaceVMP) -> None:
        """Give the runner the re-planned (or first fitted) model of the active skill, keeping the phase."""
        with self._lock:
            if skill_id == self._skill_id and self._runner is not None:
                runner = self._runner
                self._need_loop().call(lambda: runner.set_skill(model, keep_phase=True))
                self._unplayable = None  # a task-space model: playable now, if it was not fitted before

    # ------------------------------------------------------------------ the skill runner
    def play(self) -> None:
        """Play the active skill from the current phase."""
        self._run(self._skill_runner().play)

    def resume(self) -> None:
        """Continue the skill from the phase where it was stopped (paused or held mid-motion).

        Raises:
            ConflictError: No skill is active, or it was not stopped mid-motion (the message
                names its state and phase).
        """
        self._run(self._skill_runner().resume)

    def _run(self, start: Callable[[], None]) -> None:
        """Run the runner's ``start`` (play or resume) on the loop and record the run.

        Raises:
            ConflictError: No playable skill is active, or the runner refuses (its message).
        """
        if self._skill_id is None:
            raise ConflictError("no skill is active in the simulation; select a taskspace skill first")
        if self._unplayable is not None:
            raise ConflictError(self._unplayable)

        def start_and_record() -> None:  # one command: no snapshot of the run falls before its log
            start()
            self._start_run()

        try:
            self._need_loop().call(start_and_record)
        except RuntimeError as error:
            raise ConflictError(str(error)) from error

    def pause(self) -> None:
        """Freeze the phase (the hand holds the skill's pose)."""
        self._need_loop().call(self._skill_runner().pause)

    def stop(self) -> None:
        """Stop and hold: freeze the phase and hold the hand where it is (ready to correct)."""
        hold = self._skill_runner().hold

        def hold_and_record() -> None:  # one command: the run's log ends where the hand stopped
            hold()
            self._end_run("stopped")

        self._need_loop().call(hold_and_record)

    def seek(self, phase: float) -> None:
        """Jump to ``phase`` in [0, 1]."""
        runner = self._skill_runner()
        self._need_loop().call(lambda: runner.seek(phase))

    def set_speed(self, factor: float) -> None:
        """Temporal factor (> 0): 2 plays twice as fast."""
        runner = self._skill_runner()
        self._need_loop().call(lambda: runner.set_speed(factor))

    def correct(self, position: npt.ArrayLike, orientation: npt.ArrayLike) -> None:
        """Hold and move the hand to this pose (position m, quaternion wxyz)."""
        runner = self._skill_runner()
        self._need_loop().call(lambda: runner.correct(position, orientation))

    def reset(self) -> None:
        """Back to the home keyframe, phase 1."""
        self._need_loop().call(self._skill_runner().reset)
        self._end_run("stopped")

    def hand_pose(self) -> np.ndarray:
        """(7,) measured hand pose of the active arm."""
        return self._need_loop().call(self._skill_runner().hand_pose)

    def held_pose(self) -> tuple[float, np.ndarray]:
        """The phase and (7,) measured hand pose while holding (to accept as a via-point).

        Raises:
            ConflictError: No skill is active, or the runner is not holding.
        """
        runner = self._skill_runner()
        if self._skill_id is None:
            raise ConflictError("no skill is active in the simulation")

        def read() -> tuple[str, float, np.ndarray]:
            return runner.state, runner.phase, runner.hand_pose()

        state, phase, pose = self._need_loop().call(read)
        if state != "holding":
            raise ConflictError(f"stop the robot first: accept needs the state 'holding', it is {state!r}")
        return phase, pose

    # ------------------------------------------------------------------ chapter-5 tasks
    def start_task(self, name: LiveTaskName, robot: str | None = None) -> None:
        """Stop the skill runner and run task ``name`` of :data:`LIVE_TASKS` in its scene on
        ``robot`` (None: the humanoid; see :func:`~app.sim.live_tasks.task_scene`)."""
        if name not in LIVE_TASKS:
            raise NotFoundError(f"unknown task {name!r}; known tasks: {list(LIVE_TASK_NAMES)}")
        scene = task_scene(name, robot)
        with self._lock:
            self._discard_recording()
            self._end_run("stopped")
            controller = LIVE_TASKS[name].build(Scene.load(scene))
            self._runner, self._task, self._skill_id, self._unplayable = None, name, None, None
            self._out_of_reach = None
            self._swap(controller, scene)

    def stop_task(self) -> None:
        """End the running task and return to the skill runner (in the task's scene)."""
        with self._lock:
            self._need_task()
            self._load_runner(Scene.load(self._scene_name), self._scene_name)

    def set_leader_pose(self, pose: npt.ArrayLike) -> None:
        """Move the running task's leader (docking target, board, left hand) to ``pose`` (7,)."""
        task = self._need_task()
        if not isinstance(task, LeaderControl):
            raise ConflictError(f"the task {self._task!r} has no leader to move")
        self._need_loop().call(lambda: task.set_leader_pose(pose))

    def release_leader(self) -> None:
        """End dragging the leader (a no-op for tasks whose leader has no motion of its own)."""
        task = self._need_task()
        if isinstance(task, LeaderRelease):
            self._need_loop().call(task.release_leader)

    def add_leader_via_point(self, point: PoseViaPoint) -> None:
        """A via-point on the running task's leader skill (bimanual carrying: the leader only)."""
        task = self._need_task()
        if not isinstance(task, LeaderViaPoints):
            raise ConflictError(f"the task {self._task!r} has no leader skill to add a via-point to")
        self._need_loop().call(lambda: task.add_via_point(point))

    def gripped_body(self) -> int | None:
        """Id of the body the running task's push tool grips (None: no task, or one without)."""
        task = self._need_loop().controller if self._task is not None else None
        return task.gripped_body if isinstance(task, HandGrab) else None

    def grab_hand(self, displacement: npt.ArrayLike) -> None:
        """Grip the running task's hand with a person's hand ``displacement`` (3,) [m] from where
        the grip started (at most 10 cm, at most 40 N: :mod:`app.sim.grip`)."""
        task = self._need_task()
        if not isinstance(task, HandGrab):
            raise ConflictError(f"the task {self._task!r} has no hand to grip")
        self._need_loop().call(lambda: task.grab_hand(displacement))

    def release_hand(self) -> None:
        """Let go of the running task's hand."""
        task = self._need_task()
        if isinstance(task, HandGrab):
            self._need_loop().call(task.release_hand)

    def push(self, body: str, force: npt.ArrayLike, duration: float = 0.5) -> None:
        """Push ``body`` of the running task's scene with ``force`` (3,) [N] for ``duration`` [s]."""
        self._need_task()
        self._need_loop().push(body, force, duration)

    # ------------------------------------------------------------------ recording
    def start_recording(self) -> None:
        """Hold the hand and record its poses from there (the user drags it with :meth:`correct`).

        The demonstration begins when the hand first moves from this pose (see
        :class:`~app.sim.recording.Recorder`).
        """
        with self._lock:
            if self._recording is not None:
                raise ConflictError("a recording is running already")
            self.stop()
            self._recording = Recorder(self.hand_pose())

    def stop_recording(self) -> TrimmedRecording:
        """Stop recording; returns the motion, idle time before and after it trimmed.

        Raises:
            ConflictError: No recording runs, or the hand did not move (the recording ends anyway).
        """
        with self._lock:
            recorder, self._recording = self._recording, None
        if recorder is None:
            raise ConflictError("no recording is running; start one first")
        return recorder.finish()

    def recording_status(self) -> RecordingStatus | None:
        """How far the running recording got (None when none runs)."""
        recorder = self._recording
        return None if recorder is None else recorder.status()

    def recorded_path(self) -> np.ndarray:
        """(n, 3) hand positions of the running recording since the hand began to move."""
        recorder = self._recording
        return np.zeros((0, 3)) if recorder is None else recorder.positions()

    def _discard_recording(self) -> None:
        if self._recording is not None:
            logger.warning("a recording was discarded: the simulation changed skill or task")
            self._recording = None

    # ------------------------------------------------------------------ listeners
    def on_snapshot(self, listener: SnapshotListener) -> None:
        """Call ``listener(snapshot)`` at the snapshot rate (from the loop's thread)."""
        self._snapshot_listeners.append(listener)

    def on_scene(self, listener: SceneListener) -> None:
        """Call ``listener(scene)`` after a scene change."""
        self._scene_listeners.append(listener)

    def on_stage(self, listener: StageListener) -> None:
        """Call ``listener(old, new)`` when the controller's stage changes (at the snapshot rate)."""
        self._stage_listeners.append(listener)

    def set_run_listener(self, listener: RunListener | None) -> None:
        """Tell ``listener`` when runs of the active skill start and end."""
        self._run_listener = listener

    def remove_listener(self, listener: Callable[..., None]) -> None:
        """Stop calling a snapshot, scene or stage listener."""
        for listeners in (self._snapshot_listeners, self._scene_listeners, self._stage_listeners):
            if listener in listeners:
                listeners.remove(listener)  # type: ignore[arg-type]

    def _on_snapshot(self, snapshot: Snapshot) -> None:
        recording, runner = self._recording, self._runner
        if recording is not None and runner is not None:
            recording.add(snapshot.time, snapshot.hand_poses[runner.arm])
        self._run_log.add(snapshot)  # before the run's end below: its last snapshot belongs to it
        stage = snapshot.status.stage
        if self._task is None and self._running:
            if snapshot.resets > self._last_resets:
                self._end_run("failure")  # an automatic reset while playing: the sim went unstable
            elif stage == "finished":
                self._end_run("success")
        self._last_resets = snapshot.resets
        if stage != self._last_stage:
            old, self._last_stage = self._last_stage, stage
            for stage_listener in list(self._stage_listeners):
                stage_listener(old, stage)
        for listener in list(self._snapshot_listeners):
            listener(snapshot)

    # ------------------------------------------------------------------ runs
    def _start_run(self) -> None:
        skill_id = self._skill_id
        with self._run_lock:
            if self._running or skill_id is None:
                return
            self._running = True
        self._run_log.start(self.scene, self._scene_name, skill_id, self._skill_runner().arm)
        if self._run_listener is not None:
            self._run_listener.run_started(skill_id, self._scene_name)

    def _end_run(self, outcome: RunOutcome) -> None:
        with self._run_lock:
            if not self._running:
                return
            self._running = False
        self._run_log.end(outcome)
        if self._run_listener is not None:
            loop = self._loop
            self._run_listener.run_ended(outcome, 0 if loop is None else loop.resets)

    # ------------------------------------------------------------------ helpers
    def _need_loop(self) -> SimulationLoop:
        loop = self._loop
        assert loop is not None
        return loop

    def _skill_runner(self) -> SkillRunner:
        """The skill runner; ConflictError while a chapter-5 task runs instead."""
        runner = self._runner
        if runner is None:
            raise ConflictError(
                f"the task {self._task!r} is running; stop it first (POST /api/sim/task/stop)"
            )
        return runner

    def _need_task(self) -> Controller:
        if self._task is None:
            raise ConflictError(f"no task is running; start one of {list(LIVE_TASK_NAMES)} first")
        return self._need_loop().controller

    def close(self) -> None:
        """Stop the loop's thread."""
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", RuntimeWarning)
            if self._loop is not None:
                self._loop.close()
