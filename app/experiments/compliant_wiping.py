"""Compliant wiping with force predictive models (thesis sec. 5.2.3, fig. 5.13-5.14) in MuJoCo.

The humanoid wipes the inclined board (45 degrees, :mod:`app.sim.wiping.board`) with the sponge
in its right hand: a learned periodic stroke (7 x 4.9 cm ellipse, 2 s) at F_d = 8 N under the
adaptive force controller of :mod:`app.sim.wiping.compliant`. The steps follow the thesis:

1. **Normal wiping, stiff** (no predictive model yet). The velocity and force profiles of the
   wiping from 0.3 s on (after the first touchdown; the settling of the contact is included)
   train the first force predictive model (Bi-GRU MDN, L = 16 samples at 100 Hz); its scores
   on the last, held-out seconds calibrate the abnormal-score detector
   (:func:`app.sim.wiping.force_model.detector_from_normal`: horizon 1 s, up to 0.5 s of abnormal
   windows per horizon tolerated).
2. **One model + a push.** A person grabs the forearm, drags it 20 cm along the board and 10 cm
   into it over 0.8 s, holds it there until 2 s and lets go (a spring-damper grip of at most
   60 N through ``xfrc_applied``). While the arm is stiff, the stroke and the friction forces go
   wrong: the score drops, the abnormal score crosses its threshold (0.7-1 s into the push), the
   adaptive mode takes the stiffness to zero in 0.2 s and the person moves a limp arm; held
   down, the resting sponge is pressed with about 20 N, abnormal too.
3. **The failed recovery.** When the person lets go, the limp arm (gravity compensation only)
   springs off the board and comes to rest 1-2 cm above it, 5-17 cm from the moving stroke:
   no contact force, no motion. The first model never saw windows of zero velocity and zero
   force (while wiping, the tool always moves and presses), so their scores stay far below the
   floor, the abnormal score stays below the threshold, the schedule stays adaptive and the
   stiffness at zero. The robot cannot get out by itself: at zero stiffness it never produces
   the wiping profile again. This dead lock is the method's, not scripted; it is what the thesis
   reports for one model ("the velocity and force profiles during the recovery are not in the
   training dataset of the first predictive model").
4. **A second model** is trained on the velocity and force windows of that failed recovery
   (from the push's end to the end of the run), as the thesis's step 3.
5. **Two models + the same push.** The mixture (probabilities summed) still finds the push
   abnormal (a held-down, pressed sponge fits neither model), so the stiffness drops as before;
   after the release the resting arm fits the second model, the abnormal score recovers, the
   normal mode raises the stiffness (0.5 s ramp), the hand returns over the stroke, re-engages
   the contact and the first model recognises the wiping again: the robot tracks the stroke
   with high stiffness.

Recovery time: from the end of the push until the stiffness factor is back above 0.9 (null if
never). Tracking error: RMS in-plane distance between hand and stroke in board coordinates over
the run's last 2 s. The thesis gives no numbers for this experiment (fig. 5.13-5.14 are
qualitative), so the table's thesis column is empty.

A limit this shows: the second model has only seen "no contact", and it predicts a zero force
for any velocity (its band in the plot), so with the mixture every state without contact looks
normal: a push that lifted the sponge off the board would not be detected any more. This push
presses the arm onto the board, which neither model explains.

Measured (seed 0, full settings; 47-64 s wall on a loaded 2-core machine, 27 s CPU): alarm
0.66 s into the push; one model: the stiffness stays at zero for the 7 s after the push,
tracking error 128 mm RMS over the last 2 s; two models: back above 90% stiffness 0.83 s after
the push, one alarm only, 8.6 mm RMS (normal stiff wiping: 8.5 mm, 8.05 N for 8 N). Seeds 1-5 (full) and
0-7 (quick) give the same picture: recovery 0.68-0.88 s with two models, none with one, a
single alarm per run.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np
import torch

from app.experiments.report import ProgressCallback, Report, progress_bar
from app.sim.scene import Scene
from app.sim.wiping import (
    BOARD_POSE,
    CompliantWiping,
    Push,
    StepRecord,
    WipingLog,
    WipingPattern,
    detector_from_normal,
    fit_force_model,
    pose_rotation,
    predicted_normal_force,
)
from vmp.control import AbnormalScore
from vmp.control.predictive import ForcePredictiveModel, PredictiveMixture

#: Stiffness factor that counts as "back to high stiffness".
RECOVERED = 0.9
#: JSON keys of the two cases and their names in the table.
CASES = {"one_model": "one model", "two_models": "two models"}


@dataclass(frozen=True)
class Settings:
    """Sizes and times of one run [s unless said otherwise].

    Attributes:
        train_seconds: Length of the normal (stiff) wiping run for the first model.
        settle: Start of its training data (the first touchdown before it is left out).
        calibration: Last seconds of that run, held out to calibrate the detector.
        push_start: Time the push begins in the runs with models.
        push_duration: Length of the push.
        after_one: Seconds after the push with one model (the failed recovery's data).
        after_two: Seconds after the push with two models.
        n_steps: Training steps of each predictive model.
        window: L [samples at 100 Hz].
        horizon: Abnormal-score horizon.
        tolerance: Longest abnormal stretch the detector ignores.
        target_force: F_d [N].
        tail: Seconds at the end of a run for the tracking error.
        displacement: (3,) the person's hand displacement in board coordinates [m]: along the
            board (y) and into it (-z).
    """

    train_seconds: float = 20.0
    settle: float = 0.3
    calibration: float = 5.0
    push_start: float = 6.0
    push_duration: float = 2.0
    after_one: float = 7.0
    after_two: float = 8.0
    n_steps: int = 600
    window: int = 16
    horizon: float = 1.0
    tolerance: float = 0.5
    target_force: float = 8.0
    tail: float = 2.0
    displacement: tuple[float, float, float] = (0.0, 0.2, -0.1)


FULL = Settings()
QUICK = Settings(
    train_seconds=8.0, calibration=2.5, push_start=3.0, after_one=2.5, after_two=3.5, n_steps=150
)


def _push(settings: Settings) -> Push:
    world = pose_rotation(BOARD_POSE) @ np.asarray(settings.displacement, dtype=float)
    return Push(
        settings.push_start, settings.push_duration, (float(world[0]), float(world[1]), float(world[2]))
    )


def recovery_time(log: WipingLog, push: Push) -> float | None:
    """Seconds from the push's end until the stiffness factor is >= 0.9 again; None if never."""
    times, stiffness = log.array("time"), log.array("stiffness")
    back = np.nonzero((times >= push.end) & (stiffness >= RECOVERED))[0]
    return None if back.size == 0 else round(float(times[back[0]] - push.end), 6)


def tracking_rms(log: WipingLog, tail: float) -> float:
    """RMS in-plane tracking error [m] over the last ``tail`` seconds of the run."""
    times, error = log.array("time"), log.array("tracking_error")
    last = error[times >= times[-1] - tail + 1e-9]
    return float(np.sqrt(np.mean(last**2)))


def _force_rms(log: WipingLog, tail: float) -> float:
    """RMS error [N] of the normal force against F_d over the last ``tail`` seconds."""
    times = log.array("time")
    last = log.array("normal_force")[times >= times[-1] - tail + 1e-9]
    return float(np.sqrt(np.mean((last - log.records[0].target_force) ** 2)))


def _summary(log: WipingLog, push: Push, detector: AbnormalScore, tail: float) -> dict[str, Any]:
    times, stiffness, modes = log.array("time"), log.array("stiffness"), log.array("mode")
    during = (times >= push.start) & (times < push.end)
    alarms = np.nonzero((modes[1:] == "adaptive") & (modes[:-1] == "normal"))[0] + 1
    crossed = np.nonzero(during & (log.array("abnormal_score") < detector.threshold))[0]
    return {
        "recovery_time": recovery_time(log, push),
        "tracking_error_rms": tracking_rms(log, tail),
        "final_stiffness": float(stiffness[-1]),
        "min_stiffness_during_push": float(stiffness[during].min()),
        "alarm_times": [float(times[i]) for i in alarms],
        "detection_delay": None if crossed.size == 0 else round(float(times[crossed[0]] - push.start), 6),
        "normal_force_rms_error_last": _force_rms(log, tail),
    }


def _series(log: WipingLog, every: int = 5) -> dict[str, list[float | None]]:
    """Down-sampled time series (20 Hz) for the JSON; nan becomes null."""

    def clean(values: np.ndarray) -> list[float | None]:
        return [None if not np.isfinite(v) else round(float(v), 4) for v in values[::every]]

    return {
        name: clean(log.array(name))
        for name in ("time", "normal_force", "stiffness", "score", "abnormal_score", "tracking_error")
    }


def run(seed: int, out: Path, quick: bool, progress: ProgressCallback | None = None) -> Report:
    """Run the experiment; ``out`` is where the caller writes results.json and plot.png."""
    settings = QUICK if quick else FULL
    push = _push(settings)
    pattern = WipingPattern.learn(seed)
    dt = 0.01
    steps = [
        round(s / dt)
        for s in (settings.train_seconds, push.end + settings.after_one, push.end + settings.after_two)
    ]
    threads = torch.get_num_threads()
    torch.set_num_threads(1)  # small networks and one window per step: one thread is fastest
    try:
        with progress_bar("compliant-wiping", sum(steps) + 2, progress) as advance:

            def tick(_: StepRecord) -> None:
                advance()

            def wiping(
                predictor: ForcePredictiveModel | PredictiveMixture | None,
                detector: AbnormalScore | None,
                seconds: float,
                pushes: tuple[Push, ...],
            ) -> WipingLog:
                controller = CompliantWiping(
                    Scene.load("wiping"),
                    pattern,
                    target_force=settings.target_force,
                    predictor=predictor,
                    detector=detector,
                    pushes=pushes,
                    seed=seed,
                )
                return controller.run(seconds, tick)

            # 1. normal wiping with a stiff controller -> the first model and the detector
            normal = wiping(None, None, settings.train_seconds, ())
            split = settings.train_seconds - settings.calibration
            first = fit_force_model(
                normal.between(settings.settle, split), settings.window, seed, n_steps=settings.n_steps
            )
            advance()
            held_out = first.log_prob(*normal.between(split, settings.train_seconds).windows(settings.window))
            detector = detector_from_normal(held_out, dt, settings.horizon, settings.tolerance)

            # 2.-3. one model, the push, the failed recovery
            one = wiping(first, _copy(detector), push.end + settings.after_one, (push,))
            # 4. a second model from the failed recovery
            second = fit_force_model(
                one.between(push.end, np.inf), settings.window, seed + 1, n_steps=settings.n_steps
            )
            advance()
            # 5. the mixture of both, the same push
            two = wiping(
                PredictiveMixture([first, second]), _copy(detector), push.end + settings.after_two, (push,)
            )
    finally:
        torch.set_num_threads(threads)

    results = {
        "one model": _summary(one, push, detector, settings.tail),
        "two models": _summary(two, push, detector, settings.tail),
    }
    normal_tail = normal.between(split, settings.train_seconds)
    report = Report("compliant-wiping", seed, quick)
    notes = {
        "one model": "thesis: recovery fails with one model (fig. 5.13); no number given",
        "two models": "thesis: quick recovery with two models (fig. 5.14); no number given",
    }
    for name, summary in results.items():
        time = summary["recovery_time"]
        report.add(name, "returned to high stiffness (1 = yes)", float(time is not None), None, notes[name])
        if time is not None:
            report.add(
                name, "recovery time [s]", time, None, f"push end to stiffness >= {RECOVERED:g} K_p,max"
            )
        report.add(
            name,
            "tracking error RMS [mm]",
            1000.0 * summary["tracking_error_rms"],
            None,
            f"last {settings.tail:g} s, in the board plane; final stiffness {summary['final_stiffness']:.2f}",
        )
    report.add(
        "normal wiping (stiff)",
        "tracking error RMS [mm]",
        1000.0 * tracking_rms(normal, settings.calibration),
        None,
        f"normal force {np.mean(normal_tail.array('normal_force')):.2f} N for F_d = {settings.target_force:g} N",
    )
    report.data = {
        "settings": asdict(settings),
        "push": asdict(push),
        "detector": {"threshold": detector.threshold, "horizon": detector.horizon, "floor": detector.floor},
        "normal": {
            "tracking_error_rms": tracking_rms(normal, settings.calibration),
            "normal_force_mean": float(np.mean(normal_tail.array("normal_force"))),
            "normal_force_rms_error": _force_rms(normal, settings.calibration),
            "held_out_score_mean": float(np.mean(held_out)),
            "held_out_score_min": float(np.min(held_out)),
        },
        "recovery_time": {key: results[name]["recovery_time"] for key, name in CASES.items()},
        "tracking_error": {key: results[name]["tracking_error_rms"] for key, name in CASES.items()},
        "one_model": results["one model"],
        "two_models": results["two models"],
        "pattern": {"period": pattern.period, "demo_reproduction_error": pattern.demo_error},
        "series": {"one_model": _series(one), "two_models": _series(two)},
    }
    report.notes = [
        "Stroke learned from a generated (seeded) wiping demonstration on the board, in the board's frame (CC-MP); "
        "the board is inclined 45 degrees towards the robot (the flat default board is outside the tool-down workspace).",
        f"Push: a spring-damper grip on the forearm (<= 60 N) moving {settings.displacement} m in board coordinates "
        f"over {push.ramp * push.duration:g} s, held until {push.duration:g} s.",
        f"Detector: horizon {settings.horizon:g} s, threshold {detector.threshold:.1f}, floor {detector.floor:.1f} "
        f"(calibrated on {settings.calibration:g} s of held-out normal wiping).",
        "One model: the limp arm rests off the board with zero force and velocity, which the first model never saw; "
        "the stiffness stays at zero. Two models: the second, trained on that failed recovery, recognises the rest.",
    ]
    report.figure = _figure(one, two, first, second, push, detector)
    return report


def _copy(detector: AbnormalScore) -> AbnormalScore:
    """A fresh detector with the same calibration (each run integrates its own scores)."""
    return AbnormalScore(detector.threshold, detector.horizon, detector.floor)


def _figure(
    one: WipingLog,
    two: WipingLog,
    first: ForcePredictiveModel,
    second: ForcePredictiveModel,
    push: Push,
    detector: AbnormalScore,
) -> plt.Figure:
    """Fig. 5.13 / 5.14: force with the predicted band, score, abnormal score, stiffness, tracking error."""
    figure, axes = plt.subplots(5, 2, figsize=(14, 12), sharex="col")
    cases = (("one model (fig. 5.13)", one, (first,)), ("two models (fig. 5.14)", two, (first, second)))
    colours = ("tab:blue", "tab:orange")
    for column, (title, log, models) in enumerate(cases):
        t = log.array("time")
        force, score, abnormal = axes[0, column], axes[1, column], axes[2, column]
        stiffness, tracking = axes[3, column], axes[4, column]
        for i, (model, colour) in enumerate(zip(models, colours, strict=False)):
            mean, std = predicted_normal_force(model, log)
            force.fill_between(
                t,
                mean - 3 * std,
                mean + 3 * std,
                color=colour,
                alpha=0.25,
                lw=0,
                label=f"model {i + 1} mean +- 3 sigma",
            )
            force.plot(t, mean, color=colour, lw=0.8)
        force.plot(t, log.array("normal_force"), color="k", lw=0.8, label="measured normal force")
        force.axhline(log.records[0].target_force, color="tab:green", ls="--", lw=0.8, label="F_d")
        force.set(title=title, ylabel="normal force [N]")
        force.set_ylim(-5, 30)
        force.legend(fontsize=7, loc="upper right")
        score.plot(t, log.array("score"), color="tab:purple", lw=0.8)
        score.set_yscale("symlog", linthresh=10.0)
        score.axhline(detector.floor or 0.0, color="grey", ls=":", lw=0.8, label="floor")
        score.set(ylabel="score log p(F | v)")
        score.legend(fontsize=7, loc="lower left")
        abnormal.plot(t, log.array("abnormal_score"), color="tab:red", lw=0.8)
        abnormal.axhline(detector.threshold, color="k", ls="--", lw=0.8, label="threshold")
        abnormal.set(ylabel="abnormal score")
        abnormal.legend(fontsize=7, loc="lower left")
        stiffness.plot(t, log.array("stiffness"), color="tab:brown")
        stiffness.axhline(RECOVERED, color="grey", ls=":", lw=0.8)
        stiffness.set(ylabel="K_p / K_p,max", ylim=(-0.05, 1.05))
        tracking.plot(t, 1000.0 * log.array("tracking_error"), color="tab:cyan")
        tracking.set(ylabel="tracking error [mm]", xlabel="time [s]")
        for axis in axes[:, column]:
            axis.axvspan(push.start, push.end, color="gold", alpha=0.2, lw=0)
    figure.tight_layout()
    return figure
