"""Compliant wiping (thesis sec. 5.2) as a chapter-5 task of the studio's live simulation.

:class:`CompliantWipingTask` is a :class:`~app.sim.loop.Controller` wrapping
:class:`~app.sim.wiping.compliant.CompliantWiping`: one control tick per :meth:`~CompliantWipingTask.tick`,
the board as the draggable leader. The studio's push tool (``data.xfrc_applied`` on the forearm,
written by the loop) reaches the physics: the controller here keeps external forces instead of
clearing them (it has no scripted pushes).

The force predictive model and its detector are trained in a background thread
(:class:`ForceModelTraining`, one per seed and process), as in
:mod:`app.experiments.compliant_wiping` step 1 but small: :data:`TRAIN_SECONDS` of normal, stiff
wiping (faster than real time), a model of :data:`TRAIN_STEPS` training steps, the detector
calibrated on the last :data:`CALIBRATION` seconds. A task starts at once on the fallback, stiff
wiping in normal mode without adaptation (readout ``model_ready`` 0), and attaches the model at
the first tick after the training has finished (``model_ready`` 1; every task gets a fresh
detector with the same calibration).

With the one model of the thesis's fig. 5.13 a strong push takes the stiffness to zero; when
the limp arm comes to rest off the board the model never saw such windows and the stiffness
stays low (the method's dead lock, see the experiment). Restart the task to wipe again.
"""

from __future__ import annotations

import logging
import math
import threading
from concurrent.futures import Future
from dataclasses import dataclass
from types import MappingProxyType

import numpy as np
import numpy.typing as npt

from app.sim.loop import ControllerStatus, frozen
from app.sim.scene import Scene
from app.sim.wiping.compliant import CompliantWiping
from app.sim.wiping.force_model import detector_from_normal, fit_force_model
from app.sim.wiping.pattern import WipingPattern
from app.sim.wiping.records import StepRecord
from vmp.control import AbnormalScore
from vmp.control.predictive import ForcePredictiveModel

logger = logging.getLogger(__name__)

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
#: Control period [s] and the stiff approach [s] before the wiping starts.
CONTROL_DT, APPROACH = 0.01, 1.5
#: Records kept by the controller's log (at least this many, at most twice as many).
LOG_LIMIT = 500


@dataclass(frozen=True)
class TrainedForceModel:
    """What the adaptation needs: the stroke, the force predictive model, a calibrated detector."""

    pattern: WipingPattern
    model: ForcePredictiveModel
    detector: AbnormalScore


class _LiveWiping(CompliantWiping):
    """The controller keeping the external forces the loop wrote (the studio's push)."""

    def _apply_pushes(self) -> np.ndarray:
        if self.pushes:
            return super()._apply_pushes()
        return np.asarray(self.scene.data.xfrc_applied[:, :3].sum(axis=0), dtype=float)


def train_force_model(seed: int = 0) -> TrainedForceModel:
    """Record normal wiping, fit the force predictive model and calibrate its detector (seconds)."""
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
    return TrainedForceModel(pattern, model, detector)


class ForceModelTraining:
    """:func:`train_force_model` for one seed, run once in a daemon thread.

    Args:
        seed: Seed of the stroke, the recording and the model.
    """

    def __init__(self, seed: int) -> None:
        self.seed = seed
        self._future: Future[TrainedForceModel] = Future()
        thread = threading.Thread(target=self._train, name=f"ForceModelTraining-{seed}", daemon=True)
        thread.start()

    def _train(self) -> None:
        try:
            self._future.set_result(train_force_model(self.seed))
        except Exception as error:  # reported by result()
            logger.exception("training the force predictive model failed")
            self._future.set_exception(error)

    def ready(self) -> TrainedForceModel | None:
        """The trained model once the training has finished, else None.

        Raises:
            Exception: The training's own error, if it failed.
        """
        return self._future.result() if self._future.done() else None

    def wait(self, timeout: float | None = None) -> TrainedForceModel:
        """Block until the training has finished (at most ``timeout`` s) and return its result."""
        return self._future.result(timeout)


_trainings: dict[int, ForceModelTraining] = {}
_trainings_lock = threading.Lock()


def force_model_training(seed: int = 0) -> ForceModelTraining:
    """The training for ``seed``, started at the first call in this process."""
    with _trainings_lock:
        if seed not in _trainings:
            _trainings[seed] = ForceModelTraining(seed)
        return _trainings[seed]


def _finite(value: float) -> float:
    return float(value) if math.isfinite(value) else 0.0


class CompliantWipingTask:
    """Adaptive force control of the wiping hand (sec. 5.2), a :class:`~app.sim.loop.Controller`.

    Not thread-safe: another thread changes a running task through ``loop.call(...)``.

    :meth:`status` readout: ``stiffness`` (K_p / K_p,max), ``abnormal_score``, ``score``,
    ``normal_force`` [N], ``target_force`` [N], ``tracking_error`` [m], ``mode`` (0 normal, 1
    adaptive), ``threshold`` (the detector's, 0 before the model is ready), ``model_ready``
    (0 or 1); finite floats. Stages: "approaching" (the first :data:`APPROACH` seconds, moving
    stiffly over the stroke's start: done by the loop's ticks, not at construction, so a start
    answers at once), "wiping" (pressing), "compliant" (stiffness below 1 %, adaptive mode) or
    "re-engaging" (back to full stiffness, returning over the stroke).
    Phase: the stroke angle [rad] (2 pi t / period, growing).

    Args:
        scene: A freshly loaded ``wiping`` scene.
        seed: Seed of the stroke, the model and the sensor noise.
    """

    name = "compliant-wiping"

    def __init__(self, scene: Scene, seed: int = 0) -> None:
        self.scene, self.seed = scene, seed
        self.training = force_model_training(seed)
        self.pattern = WipingPattern.learn(seed)
        self.detector: AbnormalScore | None = None
        self._record: StepRecord | None = None
        self.wiping = self._controller()
        self.control_dt = self.wiping.dt

    def _controller(self) -> _LiveWiping:
        self._approach_steps = round(APPROACH / CONTROL_DT)
        return _LiveWiping(
            self.scene,
            self.pattern,
            target_force=TARGET_FORCE,
            seed=self.seed,
            log_limit=LOG_LIMIT,
            control_dt=CONTROL_DT,
            approach=0.0,
        )

    def _attach(self) -> None:
        trained = self.training.ready()
        if trained is not None:
            template = trained.detector
            self.detector = AbnormalScore(template.threshold, template.horizon, template.floor)
            self.wiping.attach_predictor(trained.model, self.detector)

    def tick(self) -> None:
        """One control tick (10 ms); attaches the model as soon as it is trained."""
        if self._approach_steps > 0:
            self._approach_steps -= 1
            self.wiping.approach_step()
            return
        if self.detector is None:
            self._attach()
        self._record = self.wiping.step()

    def reset(self) -> None:
        """Back to the home keyframe and a fresh controller (with the model if trained)."""
        self.scene.reset_home()
        self.detector, self._record = None, None
        self.wiping = self._controller()
        self._attach()

    def set_leader_pose(self, pose: npt.ArrayLike) -> None:
        """Move the board to (7,) ``pose``; the stroke follows it (CC-MP)."""
        self.wiping.board.set_board_pose(pose)

    def status(self) -> ControllerStatus:
        """Stroke phase, stage, board pose and the readout of the class docstring."""
        wiping, record, detector = self.wiping, self._record, self.detector
        factor = float(wiping.schedule.factor)
        if self._approach_steps > 0:
            stage = "approaching"
        elif wiping.engaged:
            stage = "wiping"
        elif factor < 0.01:
            stage = "compliant"
        else:
            stage = "re-engaging"
        readout = {
            "stiffness": factor,
            "abnormal_score": 0.0 if detector is None else _finite(detector.value),
            "score": 0.0 if record is None else _finite(record.score),
            "normal_force": 0.0 if record is None else float(record.normal_force),
            "target_force": float(wiping.target_force),
            "tracking_error": 0.0 if record is None else float(record.tracking_error),
            "mode": 1.0 if wiping.schedule.mode == "adaptive" else 0.0,
            "threshold": 0.0 if detector is None else _finite(detector.threshold),
            "model_ready": 0.0 if detector is None else 1.0,
        }
        return ControllerStatus(
            phase=2.0 * math.pi * float(wiping.time) / float(wiping.pattern.period),
            stage=stage,
            leader_pose=frozen(wiping.board.board_pose()),
            readout=MappingProxyType(readout),
        )
