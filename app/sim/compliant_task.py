"""Compliant wiping (thesis sec. 5.2) as a chapter-5 task of the studio's live simulation.

:class:`CompliantWipingTask` wraps :class:`~app.sim.force_control.CompliantWiping` for the
:class:`~app.sim.task_loop.TaskLoop`: one control tick per :meth:`~CompliantWipingTask.step`,
a :class:`CompliantWipingState` per tick, the board as the draggable leader. The studio's push
tool (``data.xfrc_applied`` on the forearm, written by the loop) reaches the physics: the
controller here keeps external forces instead of clearing them (it has no scripted pushes).

The force predictive model and its detector are trained at the first start, as in
:mod:`app.experiments.compliant_wiping` step 1 but small: :data:`TRAIN_SECONDS` of normal, stiff
wiping (faster than real time), a model of :data:`TRAIN_STEPS` training steps, the detector
calibrated on the last :data:`CALIBRATION` seconds. They are cached at module level, so a
second start is instant (every start gets a fresh detector with the same calibration).

With the one model of the thesis's fig. 5.13 a strong push takes the stiffness to zero; when
the limp arm comes to rest off the board the model never saw such windows and the stiffness
stays low (the method's dead lock, see the experiment). Restart the task to wipe again.
"""

from __future__ import annotations

import math
import threading
from collections.abc import Mapping
from dataclasses import dataclass, field
from types import MappingProxyType

import numpy as np
import numpy.typing as npt

from app.sim.force_control import (
    CompliantWiping,
    StepRecord,
    detector_from_normal,
    fit_force_model,
)
from app.sim.scene import Scene
from app.sim.wiping_task import WipingPattern
from vmp.control import AbnormalScore
from vmp.control.predictive import ForcePredictiveModel

#: Normal wiping [s] recorded to train the model (after the controller's approach).
TRAIN_SECONDS = 5.0
#: Start [s] of the training data (the first touchdown is left out).
SETTLE = 0.3
#: Last seconds of the normal run held out to calibrate the detector (>= the horizon).
CALIBRATION = 1.5
#: Training steps of the force predictive model, its window L and the detector's horizon [s].
TRAIN_STEPS, WINDOW, HORIZON, TOLERANCE = 100, 16, 1.0, 0.5
#: F_d [N].
TARGET_FORCE = 8.0
#: Records kept by the controller's log (at least this many, at most twice as many).
LOG_LIMIT = 500


@dataclass(frozen=True)
class CompliantWipingState:
    """The task after a control tick.

    Attributes:
        task: "compliant-wiping".
        time: Controller time [s].
        phase: Stroke phase angle [rad] (2 pi t / period, growing).
        stage: "wiping" (pressing), "compliant" (stiffness below 1 %, adaptive mode) or
            "re-engaging" (back to full stiffness, returning over the stroke).
        leader_pose: (7,) board pose.
        relative_position_error: In-plane distance [m] of the hand to the stroke, board frame.
        details: ``stiffness`` (K_p / K_p,max), ``abnormal_score``, ``score``,
            ``normal_force`` [N], ``target_force`` [N], ``tracking_error`` [m], ``mode``
            (0 normal, 1 adaptive), ``threshold`` (the detector's); finite floats.
    """

    task: str
    time: float
    phase: float
    stage: str
    leader_pose: np.ndarray
    relative_position_error: float
    details: Mapping[str, float] = field(default_factory=dict)


@dataclass(frozen=True)
class _Trained:
    pattern: WipingPattern
    model: ForcePredictiveModel
    detector: AbnormalScore


_cache: _Trained | None = None
_cache_lock = threading.Lock()


class _LiveWiping(CompliantWiping):
    """The controller keeping the external forces the task loop wrote (the studio's push)."""

    def _apply_pushes(self) -> np.ndarray:
        if self.pushes:
            return super()._apply_pushes()
        return np.asarray(self.scene.data.xfrc_applied[:, :3].sum(axis=0), dtype=float)


def trained(seed: int = 0) -> _Trained:
    """The stroke, the force predictive model and a calibrated detector (trained once, cached)."""
    global _cache
    with _cache_lock:
        if _cache is None:
            import torch

            pattern = WipingPattern.learn(seed)
            normal = CompliantWiping(Scene.load("wiping"), pattern, target_force=TARGET_FORCE, seed=seed).run(
                TRAIN_SECONDS
            )
            split = TRAIN_SECONDS - CALIBRATION
            threads = torch.get_num_threads()
            torch.set_num_threads(1)
            try:
                model = fit_force_model(normal.between(SETTLE, split), WINDOW, seed, n_steps=TRAIN_STEPS)
            finally:
                torch.set_num_threads(threads)
            held_out = model.log_prob(*normal.between(split, TRAIN_SECONDS).windows(WINDOW))
            detector = detector_from_normal(held_out, normal.records[1].time, HORIZON, TOLERANCE)
            _cache = _Trained(pattern, model, detector)
        return _cache


def _finite(value: float) -> float:
    return float(value) if math.isfinite(value) else 0.0


class CompliantWipingTask:
    """Adaptive force control of the wiping hand (sec. 5.2) for the studio's task loop; thread-safe.

    Args:
        scene: A freshly loaded ``wiping`` scene.
        seed: Seed of the stroke, the model (first start only) and the sensor noise.
    """

    name = "compliant-wiping"
    scene_name = "wiping"

    def __init__(self, scene: Scene, seed: int = 0) -> None:
        parts = trained(seed)
        template = parts.detector
        self.detector = AbnormalScore(template.threshold, template.horizon, template.floor)
        self.scene = scene
        self._lock = threading.RLock()
        self.wiping = _LiveWiping(
            scene,
            parts.pattern,
            target_force=TARGET_FORCE,
            predictor=parts.model,
            detector=self.detector,
            seed=seed,
            log_limit=LOG_LIMIT,
        )
        self.control_dt = self.wiping.dt
        self.log_limit = LOG_LIMIT
        self._record: StepRecord | None = None

    def step(self) -> StepRecord:
        """One control tick (10 ms)."""
        with self._lock:
            self._record = self.wiping.step()
            return self._record

    def set_leader_pose(self, pose: npt.ArrayLike) -> None:
        """Move the board to (7,) ``pose``; the stroke follows it (CC-MP)."""
        with self._lock:
            self.wiping.task.set_board_pose(pose)

    set_board_pose = set_leader_pose

    def state(self) -> CompliantWipingState:
        """The task after the last tick."""
        with self._lock:
            wiping, record = self.wiping, self._record
            board = np.array(wiping.task.board_pose(), dtype=float)
            board.setflags(write=False)
            factor = float(wiping.schedule.factor)
            if wiping.engaged:
                stage = "wiping"
            elif factor < 0.01:
                stage = "compliant"
            else:
                stage = "re-engaging"
            score = math.nan if record is None else record.score
            normal_force = 0.0 if record is None else record.normal_force
            tracking = 0.0 if record is None else record.tracking_error
            details = {
                "stiffness": factor,
                "abnormal_score": _finite(self.detector.value),
                "score": _finite(score),
                "normal_force": float(normal_force),
                "target_force": float(wiping.target_force),
                "tracking_error": float(tracking),
                "mode": 1.0 if wiping.schedule.mode == "adaptive" else 0.0,
                "threshold": float(self.detector.threshold),
            }
            return CompliantWipingState(
                task=self.name,
                time=float(wiping.time),
                phase=2.0 * math.pi * float(wiping.time) / float(wiping.pattern.period),
                stage=stage,
                leader_pose=board,
                relative_position_error=float(tracking),
                details=MappingProxyType(details),
            )
