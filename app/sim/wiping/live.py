"""Compliant wiping (thesis sec. 5.2) as a chapter-5 task of the studio's live simulation.

:class:`CompliantWipingTask` is a :class:`~app.sim.loop.Controller` wrapping
:class:`~app.sim.wiping.compliant.CompliantWiping`: one control tick per :meth:`~CompliantWipingTask.tick`,
the board as the draggable leader. The studio's push tool is a person's hand gripping the
wiping hand (:class:`~app.sim.grip.HandGrip`: a spring-damper of at most 40 N towards a point at
most 10 cm away, applied every tick, released when the drag ends); a push of the loop
(``data.xfrc_applied`` written by the loop, e.g. over REST) reaches the physics too.

The arm stays on the ground when it goes limp: gravity compensation (``gravcomp`` of the arm's
bodies, the sponge as payload, see :mod:`~app.sim.wiping.compliant`) and a damping floor
(:data:`LIVE_GAINS`: the joints keep half of the actuators' damping at zero stiffness, a
viscous arm that yields to a push but is not thrown by it).

The two force predictive models of fig. 5.13/5.14 are trained once per seed and process, in
memory, in a background thread (:class:`ForceModelTraining`), the way
:mod:`app.experiments.compliant_wiping` does it but small: :data:`TRAIN_SECONDS` of normal, stiff
wiping train the first model (:data:`TRAIN_STEPS` steps) and calibrate the detector on the last
:data:`CALIBRATION` seconds; a run with that model and a person's push (:data:`TRAINING_PUSH`)
ends in the method's dead lock (the limp arm rests off the board, which the first model never
saw); the windows of that failed recovery train the second model. The task starts at once on
the fallback, stiff wiping without adaptation (readout ``model_ready`` 0), and attaches the
mixture of both models at the first tick after the training has finished (``model_ready`` 1;
every task gets a fresh detector with the same calibration). After a push the mixture finds the
pushed, pressed sponge abnormal (stage "compliant"), the resting arm after the release normal
(the second model), so the stiffness ramps up again (stage "recovering") and the hand returns
over the stroke and presses again (stage "wiping").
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

from app.sim.grip import GRIP_DAMPING, GRIP_STIFFNESS, PERSON_FORCE, HandGrip
from app.sim.loop import ControllerStatus, frozen
from app.sim.scene import Scene
from app.sim.wiping.board import BOARD_POSE, pose_rotation
from app.sim.wiping.compliant import CompliantWiping
from app.sim.wiping.force_model import detector_from_normal, fit_force_model, last_normal_force
from app.sim.wiping.gains import ForceControlGains
from app.sim.wiping.pattern import WipingPattern
from app.sim.wiping.push import Push
from app.sim.wiping.records import StepRecord
from app.torch_threads import one_torch_thread
from vmp.control import AbnormalScore
from vmp.control.predictive import ForcePredictiveModel, PredictiveMixture

logger = logging.getLogger(__name__)

#: Normal wiping [s] recorded to train the first model (after the controller's approach).
TRAIN_SECONDS = 5.0
#: Start [s] of the training data (the first touchdown is left out).
SETTLE = 0.3
#: Last seconds of the normal run held out to calibrate the detector (>= the horizon).
CALIBRATION = 1.5
#: Training steps of each force predictive model, its window L and the detector's horizon [s].
TRAIN_STEPS, WINDOW, HORIZON, TOLERANCE = 100, 16, 1.0, 0.5
#: F_d [N].
TARGET_FORCE = 8.0
#: Control period [s] and the stiff approach [s] before the wiping starts.
CONTROL_DT, APPROACH = 0.01, 1.5
#: Records kept by the controller's log (at least this many, at most twice as many).
LOG_LIMIT = 500
#: Gains of the live task: the experiment's, with half the joint damping kept when limp.
LIVE_GAINS = ForceControlGains(min_damping=0.5)
#: The person's push that leads to the failed recovery the second model is trained on: a grip of
#: the wiping hand as the studio's push tool makes it, 7 cm along the board and 7 cm into it.
TRAINING_PUSH = Push(
    start=1.0,
    duration=1.5,
    displacement=tuple(float(v) for v in pose_rotation(BOARD_POSE) @ np.array([0.0, 0.07, -0.07])),  # type: ignore[arg-type]
    stiffness=GRIP_STIFFNESS,
    damping=GRIP_DAMPING,
    max_force=PERSON_FORCE,
    body="right_hand",
)
#: Seconds of the failed recovery after the push (the second model's data).
AFTER_PUSH = 2.5
#: Simulated seconds between two evaluations of the models for the readout.
EXPLAIN_PERIOD = 0.1


@dataclass(frozen=True)
class TrainedForceModels:
    """What the adaptation needs: the stroke, the two force predictive models, a calibrated detector.

    Attributes:
        pattern: The stroke.
        first: The model of normal wiping.
        second: The model of the failed recovery after a push.
        detector: The abnormal-score detector calibrated on normal wiping with the first model.
        alarmed: Whether the training push made the first model's detector alarm (else the
            second model saw no recovery and was trained on wiping).
    """

    pattern: WipingPattern
    first: ForcePredictiveModel
    second: ForcePredictiveModel
    detector: AbnormalScore
    alarmed: bool

    @property
    def mixture(self) -> PredictiveMixture:
        """Both models, their probabilities summed (fig. 5.14)."""
        return PredictiveMixture([self.first, self.second])


class _LiveWiping(CompliantWiping):
    """The controller applying the studio's grip and keeping the forces the loop wrote."""

    grip: HandGrip | None = None

    def _apply_pushes(self) -> np.ndarray:
        if self.pushes:
            return super()._apply_pushes()
        if self.grip is not None:
            self.grip.apply()
        return np.asarray(self.scene.data.xfrc_applied[:, :3].sum(axis=0), dtype=float)


def _fresh(detector: AbnormalScore) -> AbnormalScore:
    """A detector with ``detector``'s calibration and nothing integrated yet."""
    return AbnormalScore(detector.threshold, detector.horizon, detector.floor)


def train_force_models(seed: int = 0) -> TrainedForceModels:
    """The experiment's steps 1-4, small: normal wiping -> first model and detector; a push with
    one model -> the failed recovery -> second model (seconds to a minute of CPU)."""
    pattern = WipingPattern.learn(seed)

    def wiping(**options: object) -> CompliantWiping:
        return CompliantWiping(
            Scene.load("wiping"), pattern, target_force=TARGET_FORCE, gains=LIVE_GAINS, seed=seed, **options
        )

    with one_torch_thread():
        normal = wiping().run(TRAIN_SECONDS)
        split = TRAIN_SECONDS - CALIBRATION
        first = fit_force_model(normal.between(SETTLE, split), WINDOW, seed, n_steps=TRAIN_STEPS)
        held_out = first.log_prob(*normal.between(split, TRAIN_SECONDS).windows(WINDOW))
        detector = detector_from_normal(held_out, normal.records[1].time, HORIZON, TOLERANCE)
        failed = wiping(predictor=first, detector=_fresh(detector), pushes=(TRAINING_PUSH,)).run(
            TRAINING_PUSH.end + AFTER_PUSH
        )
        alarmed = "adaptive" in set(failed.array("mode"))
        if not alarmed:
            logger.warning("the training push did not alarm the detector; the second model learns wiping")
        second = fit_force_model(
            failed.between(TRAINING_PUSH.end, math.inf), WINDOW, seed + 1, n_steps=TRAIN_STEPS
        )
    return TrainedForceModels(pattern, first, second, detector, alarmed)


class ForceModelTraining:
    """:func:`train_force_models` for one seed, run once in a background thread.

    Args:
        seed: Seed of the stroke, the recordings and the models.
    """

    def __init__(self, seed: int) -> None:
        self.seed = seed
        self._future: Future[TrainedForceModels] = Future()
        # not a daemon: the interpreter waits for it at exit (torch in a daemon thread that is still
        # training when Python finalizes crashes the process)
        thread = threading.Thread(target=self._train, name=f"ForceModelTraining-{seed}")
        thread.start()

    def _train(self) -> None:
        try:
            self._future.set_result(train_force_models(self.seed))
        except Exception as error:  # reported by result()
            logger.exception("training the force predictive models failed")
            self._future.set_exception(error)

    def ready(self) -> TrainedForceModels | None:
        """The trained models once the training has finished, else None.

        Raises:
            Exception: The training's own error, if it failed.
        """
        return self._future.result() if self._future.done() else None

    def wait(self, timeout: float | None = None) -> TrainedForceModels:
        """Block until the training has finished (at most ``timeout`` s) and return its result."""
        return self._future.result(timeout)


_trainings: dict[int, ForceModelTraining] = {}
_trainings_lock = threading.Lock()


def force_model_training(seed: int = 0) -> ForceModelTraining:
    """The training for ``seed``, started at the first call in this process (kept in memory)."""
    with _trainings_lock:
        if seed not in _trainings:
            _trainings[seed] = ForceModelTraining(seed)
        return _trainings[seed]


def _finite(value: float) -> float:
    return float(value) if math.isfinite(value) else 0.0


class CompliantWipingTask:
    """Adaptive force control of the wiping hand (sec. 5.2), a :class:`~app.sim.loop.Controller`.

        Not thread-safe: another thread changes a running task through ``loop.call(...)``.

        Stages: "approaching" (the first :data:`APPROACH` seconds, moving stiffly over the stroke's
        start: done by the loop's ticks, not at construction, so a start answers at once),
        "wiping" (stiff, pressing, tracking the stroke), "compliant" (the detector's adaptive mode:
        the stiffness falls to zero and the arm yields) and "recovering" (normal mode again: the
        stiffness rises, the hand returns over the stroke before it presses again).
        Phase: the stroke angle [rad] (2 pi t / period, growing).

        :meth:`status` readout, finite floats: ``stiffness`` (K_p / K_p,max), ``abnormal_score``,
        ``threshold`` (the detector's; both 0 before the models are ready), ``score`` (log p of the
        last force window under the mixture), ``normal_force`` and ``target_force`` [N],
        ``predicted_force`` [N] (the first model's mean normal force for the last window) and
        ``force_error`` [N] (measured minus predicted), ``explained_by`` (0 none yet, 1 the wiping
        model, 2 the recovery model: the model giving the last window the higher probability),
        ``push_force`` [N] (external force on the arm), ``tracking_error`` [m] (in the board plane),
        ``stage_time`` [s] (time in the current stage), ``recovery_time`` [s] (of the last recovery:
    from the end of the push on the compliant arm back to stiff wiping; 0 before one), ``mode`` (0 normal, 1 adaptive),
        ``model_ready`` (0 or 1), ``period`` [s] (the stroke's).

        Args:
            scene: A freshly loaded ``wiping`` scene.
            seed: Seed of the stroke, the models and the sensor noise.
    """

    name = "compliant-wiping"

    def __init__(self, scene: Scene, seed: int = 0) -> None:
        self.scene, self.seed = scene, seed
        self.training = force_model_training(seed)
        self.pattern = WipingPattern.learn(seed)
        self.grip = HandGrip(scene, "right_hand")
        self.control_dt = CONTROL_DT
        self._restart()

    def _restart(self) -> None:
        self.models: TrainedForceModels | None = None
        self.detector: AbnormalScore | None = None
        self._record: StepRecord | None = None
        self._approach_steps = round(APPROACH / CONTROL_DT)
        self._stage, self._stage_since = "approaching", 0.0
        self._released: float | None = None  # when the last push ended [s]
        self._pushed = False  # whether the last tick was pushed
        self._recovery = 0.0
        self._explained: tuple[float, float, float] = (0.0, 0.0, 0.0)  # predicted, explained_by, time
        self.wiping = _LiveWiping(
            self.scene,
            self.pattern,
            gains=LIVE_GAINS,
            target_force=TARGET_FORCE,
            seed=self.seed,
            log_limit=LOG_LIMIT,
            control_dt=CONTROL_DT,
            approach=0.0,
        )
        self.wiping.grip = self.grip
        self.control_dt = self.wiping.dt

    def _attach(self) -> None:
        trained = self.training.ready()
        if trained is not None:
            self.models, self.detector = trained, _fresh(trained.detector)
            self.wiping.attach_predictor(trained.mixture, self.detector)

    def tick(self) -> None:
        """One control tick (10 ms); attaches the models as soon as they are trained."""
        if self._approach_steps > 0:
            self._approach_steps -= 1
            self.grip.apply()
            self.wiping.approach_step()
        else:
            if self.detector is None:
                self._attach()
            with one_torch_thread():
                self._record = self.wiping.step()
        now, stage = float(self.scene.data.time), self._current_stage()
        pushed = self._record is not None and bool(np.any(self._record.push))
        if self._pushed and not pushed:  # the person let go (the arm may be recovering already)
            self._released = now
        self._pushed = pushed
        if stage != self._stage:
            if stage == "wiping" and self._stage == "recovering" and self._released is not None:
                self._recovery, self._released = now - self._released, None
            self._stage, self._stage_since = stage, now

    def _current_stage(self) -> str:
        wiping = self.wiping
        if self._approach_steps > 0:
            return "approaching"
        if wiping.schedule.mode == "adaptive":
            return "compliant"
        return "wiping" if wiping.engaged else "recovering"

    def reset(self) -> None:
        """Back to the home keyframe and a fresh controller (with the models if trained)."""
        self.grip.release()
        self.scene.reset_home()
        self._restart()
        self._attach()

    def set_leader_pose(self, pose: npt.ArrayLike) -> None:
        """Move the board to (7,) ``pose``; the stroke follows it (CC-MP)."""
        self.wiping.board.set_board_pose(pose)

    @property
    def gripped_body(self) -> int:
        """Id of the body the push tool grips: the wiping hand."""
        return self.grip.body

    def grab_hand(self, displacement: npt.ArrayLike) -> None:
        """Grip the wiping hand with a person's hand ``displacement`` (3,) [m] from where the grip
        started (:class:`~app.sim.grip.HandGrip`), from the next tick on."""
        self.grip.hold(displacement)

    def release_hand(self) -> None:
        """Let go of the wiping hand."""
        self.grip.release()

    def _explain(self) -> tuple[float, float]:
        """The first model's predicted normal force [N] for the last window and which model
        explains the window better (0, 1 or 2), re-evaluated every :data:`EXPLAIN_PERIOD` s."""
        predicted, explained_by, at = self._explained
        models, windows, now = self.models, self.wiping.windows(), float(self.wiping.time)
        if models is None or windows is None or (now - at < EXPLAIN_PERIOD and explained_by > 0):
            return predicted, explained_by
        velocities, forces = windows[0][None], windows[1][None]
        with one_torch_thread():
            mean, _ = last_normal_force(models.first, velocities)
            first = float(models.first.log_prob(velocities, forces)[0])
            second = float(models.second.log_prob(velocities, forces)[0])
        self._explained = (_finite(float(mean[0])), 1.0 if first >= second else 2.0, now)
        return self._explained[0], self._explained[1]

    def status(self) -> ControllerStatus:
        """Stroke phase, stage, board pose and the readout of the class docstring."""
        wiping, record, detector = self.wiping, self._record, self.detector
        predicted, explained_by = self._explain()
        normal_force = 0.0 if record is None else float(record.normal_force)
        push = 0.0 if record is None else float(np.linalg.norm(record.push))
        readout = {
            "stiffness": float(wiping.schedule.factor),
            "abnormal_score": 0.0 if detector is None else _finite(detector.value),
            "threshold": 0.0 if detector is None else _finite(detector.threshold),
            "score": 0.0 if record is None else _finite(record.score),
            "normal_force": normal_force,
            "target_force": float(wiping.target_force),
            "predicted_force": predicted,
            "force_error": normal_force - predicted if self.models is not None else 0.0,
            "explained_by": explained_by,
            "push_force": push,
            "tracking_error": 0.0 if record is None else float(record.tracking_error),
            "stage_time": float(self.scene.data.time) - self._stage_since,
            "recovery_time": self._recovery,
            "mode": 1.0 if wiping.schedule.mode == "adaptive" else 0.0,
            "model_ready": 0.0 if detector is None else 1.0,
            "period": float(wiping.pattern.period),
        }
        return ControllerStatus(
            phase=2.0 * math.pi * float(wiping.time) / float(wiping.pattern.period),
            stage=self._stage,
            leader_pose=frozen(wiping.board.board_pose()),
            readout=MappingProxyType(readout),
        )
