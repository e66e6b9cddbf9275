"""The execution log: what the simulation did during the last run of a skill, bounded.

The :class:`~app.service.simulation.Simulation` feeds its :class:`RunLog` every snapshot of the
loop (:class:`~app.sim.loop.Snapshot`, at the snapshot rate) from a run's start (play or resume)
to its end (goal reached, stopped, reset or failed). Each sample keeps only what a log needs:
the arms' joint positions and velocities, every hand's pose, the pose the runner commanded
(planned), and the wrist force/torque of arms that have sensors. At most
:data:`MAX_RUN_SAMPLES` samples are kept (the earliest are dropped, and counted). The run ends
as a frozen :class:`RecordedRun`; the next run's start replaces it.
"""

from __future__ import annotations

import threading
from collections import deque
from dataclasses import dataclass, replace
from types import MappingProxyType
from typing import Any

import mujoco
import numpy as np

from app.sim.loop import Snapshot, frozen
from app.sim.scene import Scene

#: Most samples of one run: 10 minutes at the default snapshot rate of 30 Hz (about 5 MB).
MAX_RUN_SAMPLES = 18_000


@dataclass(frozen=True)
class Wrist:
    """Where an arm's wrist force/torque sensor lies in ``sensordata``.

    Attributes:
        force: First address of the (3,) force [N]. torque: of the (3,) torque [N m].
        frame: Name of the site both are measured in (MuJoCo: the sensor site's frame).
    """

    force: int
    torque: int
    frame: str


@dataclass(frozen=True)
class RecordedRun:
    """The samples of one run of a skill (arrays read-only, one row per snapshot).

    Attributes:
        skill_id: The skill played. scene: Its scene's name. arm: The arm that played it.
        outcome: "success", "failure", "stopped", or "running" while it lasts.
        joint_names: (j,) every arm's joints (robot.toml order).
        time: (n,) simulation time [s]. phase: (n,) the skill's phase. stage: (n,) the runner's stage.
        positions: (n, j) joint positions [rad]. velocities: (n, j) joint velocities [rad/s].
        hand_poses: Per arm, (n, 7) measured hand-site pose [x, y, z in m, qw, qx, qy, qz].
        planned: (n, 7) the pose commanded to ``arm``'s hand, same layout (NaN before a command).
        wrenches: Per arm with wrist sensors, (n, 6) force [N] and torque [N m] in ``frames[arm]``.
        frames: Per arm with wrist sensors, the site they measure in.
        dropped: Earliest samples dropped to stay within :data:`MAX_RUN_SAMPLES`.
    """

    skill_id: int
    scene: str
    arm: str
    outcome: str
    joint_names: tuple[str, ...]
    time: np.ndarray
    phase: np.ndarray
    stage: tuple[str, ...]
    positions: np.ndarray
    velocities: np.ndarray
    hand_poses: MappingProxyType[str, np.ndarray]
    planned: np.ndarray
    wrenches: MappingProxyType[str, np.ndarray]
    frames: MappingProxyType[str, str]
    dropped: int


@dataclass(frozen=True)
class _Layout:
    """Where a run's figures lie in a snapshot of its scene."""

    arms: tuple[str, ...]
    joint_names: tuple[str, ...]
    qpos: np.ndarray  # (j,) addresses in qpos
    qvel: np.ndarray  # (j,) addresses in qvel
    wrists: dict[str, Wrist]

    @classmethod
    def of(cls, scene: Scene) -> _Layout:
        model = scene.model
        wrists = {}
        for name, arm in scene.config.arms.items():
            if arm.force_sensor is None or arm.torque_sensor is None:
                continue
            force, torque = (
                mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SENSOR, s)
                for s in (arm.force_sensor, arm.torque_sensor)
            )
            site = mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_SITE, int(model.sensor_objid[force])) or ""
            wrists[name] = Wrist(int(model.sensor_adr[force]), int(model.sensor_adr[torque]), site)
        return cls(
            arms=tuple(scene.arms),
            joint_names=tuple(j for arm in scene.config.arms.values() for j in arm.joints),
            qpos=np.concatenate([scene.arm(a).qpos for a in scene.arms]),
            qvel=np.concatenate([scene.arm(a).qvel for a in scene.arms]),
            wrists=wrists,
        )


@dataclass
class _Run:
    """The current or last run: what it is and how it went (changed under the log's lock)."""

    skill_id: int
    scene: str
    arm: str
    layout: _Layout
    outcome: str = "running"
    dropped: int = 0


class RunLog:
    """The samples of the current or last run; thread-safe (the loop adds, routes read).

    Args:
        max_samples: Most samples kept per run (the earliest are dropped beyond it).
    """

    def __init__(self, max_samples: int = MAX_RUN_SAMPLES) -> None:
        if max_samples < 1:
            raise ValueError(f"max_samples must be >= 1, got {max_samples}")
        self._lock = threading.Lock()
        self._samples: deque[tuple[Any, ...]] = deque(maxlen=max_samples)
        self._run: _Run | None = None

    def start(self, scene: Scene, scene_name: str, skill_id: int, arm: str) -> None:
        """Begin a new run of ``skill_id`` played by ``arm`` in ``scene`` (the last one is dropped)."""
        layout = _Layout.of(scene)
        with self._lock:
            self._samples.clear()
            self._run = _Run(skill_id, scene_name, arm, layout)

    def add(self, snapshot: Snapshot) -> None:
        """Keep what the log needs of ``snapshot`` (nothing unless a run is going on)."""
        with self._lock:
            run = self._run
            if run is None or run.outcome != "running":
                return
            layout = run.layout
            status = snapshot.status
            wrench = {
                arm: np.concatenate(
                    [snapshot.sensordata[w.force : w.force + 3], snapshot.sensordata[w.torque : w.torque + 3]]
                )
                for arm, w in layout.wrists.items()
            }
            if len(self._samples) == self._samples.maxlen:
                run.dropped += 1
            self._samples.append(
                (
                    snapshot.time,
                    status.phase,
                    status.stage,
                    snapshot.qpos[layout.qpos],
                    snapshot.qvel[layout.qvel],
                    dict(snapshot.hand_poses),
                    np.full(7, np.nan) if status.target_pose is None else status.target_pose,
                    wrench,
                )
            )

    def end(self, outcome: str) -> None:
        """The current run ended with ``outcome`` ("success", "failure" or "stopped")."""
        with self._lock:
            if self._run is not None and self._run.outcome == "running":
                self._run.outcome = outcome

    def last(self) -> RecordedRun | None:
        """The current (outcome "running") or last run, None before the first."""
        with self._lock:
            if self._run is None:
                return None
            run, samples = replace(self._run), list(self._samples)
        layout = run.layout
        columns = list(zip(*samples, strict=True)) or [()] * 8
        time, phase, stage, positions, velocities, hands, planned, wrenches = columns
        j = len(layout.joint_names)
        return RecordedRun(
            skill_id=run.skill_id,
            scene=run.scene,
            arm=run.arm,
            outcome=run.outcome,
            joint_names=layout.joint_names,
            time=frozen(time),
            phase=frozen(phase),
            stage=tuple(stage),
            positions=frozen(np.reshape(positions, (-1, j))),
            velocities=frozen(np.reshape(velocities, (-1, j))),
            hand_poses=MappingProxyType(
                {a: frozen(np.reshape([h[a] for h in hands], (-1, 7))) for a in layout.arms}
            ),
            planned=frozen(np.reshape(planned, (-1, 7))),
            wrenches=MappingProxyType(
                {a: frozen(np.reshape([w[a] for w in wrenches], (-1, 6))) for a in layout.wrists}
            ),
            frames=MappingProxyType({a: w.frame for a, w in layout.wrists.items()}),
            dropped=run.dropped,
        )
