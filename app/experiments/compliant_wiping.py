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

6. **Held-out pushes.** Both controllers (one model; the two models as trained above) meet
   pushes the second model never saw (:data:`HELD_OUT`, a fixed grid): the studio's grip on the
   forearm (at most 40 N, 10 cm, :mod:`app.sim.grip`) pressing into the board, lifting off it,
   along it, up and down the slope and diagonally, starting 0-1.5 s after the training push's
   start (other phases of the 2 s stroke), for 0.5-3 s, with 10-40 N. Each run lasts until
   ``after_two`` seconds after its push.

Recovery time: from the end of the push until the stiffness factor is back above 0.9 for good
(to the end of the run; 0 if already stiff when the person lets go; null if it never fell below
0.9, "stayed stiff", or ends below: a brief flicker back above 0.9 before a second alarm does not
count). Tracking error: RMS in-plane distance between hand and stroke in board coordinates over
the run's last 2 s. The thesis gives no numbers for this experiment (fig. 5.13-5.14 are
qualitative), so the table's thesis column is empty. Rows: the training push's (as fig.
5.13-5.14) and, per controller, over the held-out pushes: the share that made the arm compliant,
the share of those it recovered from, the median and largest recovery time, the median tracking
error; every push's alarm, outcome and error are in the notes, the JSON (``held_out``) and the
figure's bottom panel.

A limit: the second model has only seen "no contact", and it predicts a zero force for any
velocity (its band in the plot), so with the mixture every state without contact looks normal.
The held-out lifting push does not show it, though: the stiff arm and the force PID keep the
sponge on the board against the grip's 40 N (seen in the quick run of seed 0: the force stays
near 8 N while pulled), and the disturbed force profile is found abnormal late (1-1.2 s into the
1.5 s push in the quick runs, 0.55 s after the release in the full one); then the arm goes limp
and only the two models bring it back. The weaker pushes that the force PID absorbs are not
detected at all: both controllers stay stiff and keep wiping (right for the 10 N touch,
arguable for the 30 N push down the slope).

Measured (seed 0, full settings, 8 held-out pushes: 398 s wall on a 2-core machine at load 6-7
shared with other jobs, 163 s CPU; without the held-out pushes it was 27 s CPU). Training push:
alarm 0.66 s into it; one model: the stiffness stays at zero, 128 mm RMS tracking over the last
2 s; two models: back above 90% stiffness 0.83 s after the push, one alarm, 8.6 mm (normal stiff
wiping: 8.5 mm, 8.05 N for 8 N). Held-out pushes: 6 of 8 make the arm compliant (alarm 0.78-2.05
s after their start), the same 6 for both controllers; the 10 N touch and the 30 N push down
the slope are not detected (both controllers stay stiff, 8.6 mm). One model recovers from none
of the 6 (65-94 mm RMS at the end; on the lifting push the stiffness is back above 0.9 for an
instant between two alarms and ends at zero); two models recover from all 6, 0.86-1.76 s after
the push's end (median 1.06 s; 1.76 s on the lifting push, after a second alarm 0.16 s after
the first), 8.5-8.6 mm at the end. Quick runs (3 held-out pushes) of seeds 0-2: one model never
recovers, two models recover from every push that made the arm compliant (seed 2's 20 N push is
not detected).
"""

from __future__ import annotations

from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

from app.experiments.report import ProgressCallback, Report, one_torch_thread, progress_bar
from app.sim.grip import GRIP_DAMPING, GRIP_STIFFNESS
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
        held_out: How many of :data:`HELD_OUT` (the first ones) are evaluated.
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
    held_out: int = 8


@dataclass(frozen=True)
class HeldOutPush:
    """A person's push the second model was not trained on: the studio's grip on the forearm.

    Attributes:
        name: What the person does.
        delay: Start [s] after :attr:`Settings.push_start` (the stroke's period is 2 s).
        duration: Length of the push [s] (the hand moves over its first 40%, then holds).
        displacement: (3,) the person's hand displacement in board coordinates [m] (x up the
            slope, y along the board, z out of it), at most :data:`~app.sim.grip.PERSON_REACH`.
        force: Largest force of the grip [N], at most :data:`~app.sim.grip.PERSON_FORCE`.
    """

    name: str
    delay: float
    duration: float
    displacement: tuple[float, float, float]
    force: float

    def push(self, settings: Settings) -> Push:
        """The push in the world, the studio's grip spring and damping."""
        return Push(
            settings.push_start + self.delay,
            self.duration,
            _world(self.displacement),
            stiffness=GRIP_STIFFNESS,
            damping=GRIP_DAMPING,
            max_force=self.force,
        )


#: The held-out pushes: a fixed grid of what a person standing by the board does, within the
#: studio's limits (<= 40 N, <= 10 cm), at other phases of the stroke, for 0.5-3 s. The first
#: three (the quick run's) vary the direction (into, off, along the board), the phase, the length
#: and the force.
HELD_OUT = (
    HeldOutPush("press into the board", 0.75, 1.5, (0.0, 0.0, -0.10), 40.0),
    HeldOutPush("lift off the board", 0.0, 1.5, (0.0, 0.0, 0.10), 40.0),
    HeldOutPush("gentle, along and into", 1.5, 2.0, (0.0, 0.07, -0.07), 20.0),
    HeldOutPush("short tap sideways", 0.5, 0.5, (0.0, -0.08, 0.0), 40.0),
    HeldOutPush("up the slope", 1.0, 1.5, (0.10, 0.0, 0.0), 40.0),
    HeldOutPush("down the slope and into", 0.25, 1.2, (-0.07, 0.0, -0.07), 30.0),
    HeldOutPush("long hold, diagonal", 0.5, 3.0, (0.05, 0.05, -0.05), 40.0),
    HeldOutPush("light touch", 1.25, 1.0, (0.0, 0.05, -0.05), 10.0),
)

FULL = Settings()
QUICK = Settings(
    train_seconds=8.0, calibration=2.5, push_start=3.0, after_one=2.5, after_two=3.5, n_steps=150, held_out=3
)


def _world(displacement: tuple[float, float, float]) -> tuple[float, float, float]:
    """(3,) board-frame displacement [m] in the world (the board's default pose)."""
    world = pose_rotation(BOARD_POSE) @ np.asarray(displacement, dtype=float)
    return (float(world[0]), float(world[1]), float(world[2]))


def _push(settings: Settings) -> Push:
    """The training push (a firmer grip than the studio's, 60 N, 22 cm)."""
    return Push(settings.push_start, settings.push_duration, _world(settings.displacement))


def recovery_time(log: WipingLog, push: Push) -> float | None:
    """Seconds from the push's end until the stiffness factor is >= 0.9 for good (to the end of
    the run) after it fell below from the push's start on; 0 if stiff again when the person
    lets go; None if it never fell or ends below (a flicker back above 0.9 does not count)."""
    times, stiffness = log.array("time"), log.array("stiffness")
    below = np.nonzero((times >= push.start) & (stiffness < RECOVERED))[0]
    if below.size == 0 or below[-1] == len(times) - 1:
        return None
    return round(max(float(times[below[-1] + 1]) - push.end, 0.0), 6)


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
    """A run's figures: ``detection_delay`` [s] (first abnormal score below the threshold from
    the push's start on, after it), ``compliant`` (the stiffness fell below 0.9 from the push's
    start on), ``recovery_time`` [s] (:func:`recovery_time`), tracking and force errors."""
    times, stiffness, modes = log.array("time"), log.array("stiffness"), log.array("mode")
    during, since = (times >= push.start) & (times < push.end), times >= push.start
    alarms = np.nonzero((modes[1:] == "adaptive") & (modes[:-1] == "normal"))[0] + 1
    crossed = np.nonzero(since & (log.array("abnormal_score") < detector.threshold))[0]
    return {
        "push": asdict(push),
        "compliant": bool(stiffness[since].min() < RECOVERED),
        "recovery_time": recovery_time(log, push),
        "tracking_error_rms": tracking_rms(log, tail),
        "final_stiffness": float(stiffness[-1]),
        "min_stiffness_during_push": float(stiffness[during].min()),
        "min_stiffness_after_push_start": float(stiffness[since].min()),
        "alarm_times": [float(times[i]) for i in alarms],
        "detection_delay": None if crossed.size == 0 else round(float(times[crossed[0]] - push.start), 6),
        "normal_force_rms_error_last": _force_rms(log, tail),
    }


def held_out_summary(cases: list[dict[str, Any]]) -> dict[str, Any]:
    """Shares and statistics over the held-out pushes' summaries (:func:`_summary`).

    ``recovered_share`` is of the pushes that made the arm compliant (None if none did); the
    recovery times [s] are the recovered ones'; the tracking error [m] is over every push.
    """
    compliant = [case for case in cases if case["compliant"]]
    times = [case["recovery_time"] for case in compliant if case["recovery_time"] is not None]
    return {
        "n": len(cases),
        "compliant_share": len(compliant) / len(cases),
        "recovered_share": len(times) / len(compliant) if compliant else None,
        "recovery_time_median": float(np.median(times)) if times else None,
        "recovery_time_max": float(np.max(times)) if times else None,
        "tracking_error_rms_median": float(np.median([case["tracking_error_rms"] for case in cases])),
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
    held_out = [case.push(settings) for case in HELD_OUT[: settings.held_out]]
    pattern = WipingPattern.learn(seed)
    dt = 0.01
    seconds = [
        settings.train_seconds,
        push.end + settings.after_one,
        push.end + settings.after_two,
        *(2 * (p.end + settings.after_two) for p in held_out),
    ]
    with one_torch_thread():
        with progress_bar("compliant-wiping", sum(round(s / dt) for s in seconds) + 2, progress) as advance:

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
            scores = first.log_prob(*normal.between(split, settings.train_seconds).windows(settings.window))
            detector = detector_from_normal(scores, dt, settings.horizon, settings.tolerance)

            # 2.-3. one model, the push, the failed recovery
            one = wiping(first, _copy(detector), push.end + settings.after_one, (push,))
            # 4. a second model from the failed recovery
            second = fit_force_model(
                one.between(push.end, np.inf), settings.window, seed + 1, n_steps=settings.n_steps
            )
            advance()
            mixture = PredictiveMixture([first, second])
            # 5. the mixture of both, the same push
            two = wiping(mixture, _copy(detector), push.end + settings.after_two, (push,))
            # 6. both controllers on the held-out pushes
            evaluated = {
                key: [
                    _summary(
                        wiping(model, _copy(detector), p.end + settings.after_two, (p,)),
                        p,
                        detector,
                        settings.tail,
                    )
                    for p in held_out
                ]
                for key, model in (("one_model", first), ("two_models", mixture))
            }

    results = {
        "one model": _summary(one, push, detector, settings.tail),
        "two models": _summary(two, push, detector, settings.tail),
    }
    normal_tail = normal.between(split, settings.train_seconds)
    report = Report("compliant-wiping", seed, quick)
    _training_rows(report, results, settings)
    held_out_summaries = {key: held_out_summary(cases) for key, cases in evaluated.items()}
    _held_out_rows(report, held_out_summaries, settings.tail)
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
            "held_out_score_mean": float(np.mean(scores)),
            "held_out_score_min": float(np.min(scores)),
        },
        "recovery_time": {key: results[name]["recovery_time"] for key, name in CASES.items()},
        "tracking_error": {key: results[name]["tracking_error_rms"] for key, name in CASES.items()},
        "one_model": results["one model"],
        "two_models": results["two models"],
        "held_out": {
            "pushes": [asdict(case) for case in HELD_OUT[: settings.held_out]],
            **{key: {"summary": held_out_summaries[key], "cases": cases} for key, cases in evaluated.items()},
        },
        "pattern": {"period": pattern.period, "demo_reproduction_error": pattern.demo_error},
        "series": {"one_model": _series(one), "two_models": _series(two)},
    }
    report.notes = [
        "Stroke learned from a generated (seeded) wiping demonstration on the board, in the board's frame (CC-MP); "
        "the board is inclined 45 degrees towards the robot (the flat default board is outside the tool-down workspace).",
        f"Training push: a spring-damper grip on the forearm (<= 60 N) moving {settings.displacement} m in board "
        f"coordinates over {push.ramp * push.duration:g} s, held until {push.duration:g} s.",
        f"Detector: horizon {settings.horizon:g} s, threshold {detector.threshold:.1f}, floor {detector.floor:.1f} "
        f"(calibrated on {settings.calibration:g} s of held-out normal wiping).",
        "One model: the limp arm rests off the board with zero force and velocity, which the first model never saw; "
        "the stiffness stays at zero. Two models: the second, trained on that failed recovery, recognises the rest.",
        f"Held-out pushes: the studio's grip (<= 40 N, <= 10 cm) on the forearm, {settings.held_out} of a fixed grid "
        "(start after the training push's start, duration, board-frame displacement, force); per push, one model | two models:",
        *(
            _held_out_note(case, one_case, two_case)
            for case, one_case, two_case in zip(
                HELD_OUT, evaluated["one_model"], evaluated["two_models"], strict=False
            )
        ),
    ]
    report.figure = _figure(one, two, first, second, push, detector, evaluated)
    return report


def _training_rows(report: Report, results: dict[str, dict[str, Any]], settings: Settings) -> None:
    """The training push's rows (fig. 5.13-5.14), as before the held-out evaluation."""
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


def _held_out_rows(report: Report, summaries: dict[str, dict[str, Any]], tail: float) -> None:
    """One model's and two models' figures over the held-out pushes (no thesis numbers)."""
    for key, summary in summaries.items():
        method = f"{CASES[key]}, held-out pushes"
        n = summary["n"]
        report.add(method, "went compliant (share)", summary["compliant_share"], None, f"of {n} pushes")
        if summary["recovered_share"] is not None:
            report.add(
                method,
                "recovered (share)",
                summary["recovered_share"],
                None,
                "of the pushes that made it compliant",
            )
        if summary["recovery_time_median"] is not None:
            report.add(
                method, "recovery time, median [s]", summary["recovery_time_median"], None, "recovered pushes"
            )
            report.add(
                method, "recovery time, max [s]", summary["recovery_time_max"], None, "recovered pushes"
            )
        report.add(
            method,
            "tracking error RMS, median [mm]",
            1000.0 * summary["tracking_error_rms_median"],
            None,
            f"last {tail:g} s, over all {n} pushes",
        )


def _outcome(case: dict[str, Any]) -> str:
    """One controller's result on one push, in words."""
    delay = "no alarm" if case["detection_delay"] is None else f"alarm +{case['detection_delay']:.2f} s"
    if not case["compliant"]:
        state = "stayed stiff"
    elif case["recovery_time"] is None:
        state = "never recovered"
    else:
        state = f"recovered {case['recovery_time']:.2f} s after the push"
    return (
        f"{delay}, {state}, {len(case['alarm_times'])} alarm(s), {1000.0 * case['tracking_error_rms']:.1f} mm"
    )


def _held_out_note(case: HeldOutPush, one: dict[str, Any], two: dict[str, Any]) -> str:
    """A held-out push and both controllers' results, one line."""
    return (
        f"{case.name} (+{case.delay:g} s, {case.duration:g} s, {case.displacement} m, {case.force:g} N): "
        f"{_outcome(one)} | {_outcome(two)}"
    )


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
    held_out: dict[str, list[dict[str, Any]]],
) -> plt.Figure:
    """Fig. 5.13 / 5.14 (force with the predicted band, score, abnormal score, stiffness,
    tracking error) for the training push, and below it the recovery time per held-out push."""
    figure = plt.figure(figsize=(14, 15))
    grid = figure.add_gridspec(6, 2, height_ratios=(1, 1, 1, 1, 1, 1.3))
    axes = np.empty((5, 2), dtype=object)
    for row in range(5):
        for column in range(2):
            share = None if row == 0 else axes[0, column]
            axes[row, column] = figure.add_subplot(grid[row, column], sharex=share)
            axes[row, column].tick_params(labelbottom=row == 4)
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
    _recovery_panel(figure.add_subplot(grid[5, :]), held_out)
    figure.tight_layout()
    return figure


def _recovery_panel(axis: plt.Axes, held_out: dict[str, list[dict[str, Any]]]) -> None:
    """Bars of the recovery time per held-out push and controller; a label where there is none."""
    names = [case.name for case in HELD_OUT[: len(held_out["two_models"])]]
    width = 0.38
    for i, (key, colour) in enumerate((("one_model", "tab:blue"), ("two_models", "tab:orange"))):
        x = np.arange(len(names)) + (i - 0.5) * width
        times = [case["recovery_time"] for case in held_out[key]]
        axis.bar(x, [np.nan if t is None else t for t in times], width, color=colour, label=CASES[key])
        for xi, case in zip(x, held_out[key], strict=True):
            if case["recovery_time"] is None:
                label = "never" if case["compliant"] else "stiff"
                axis.text(xi, 0.02, label, ha="center", va="bottom", rotation=90, fontsize=8, color=colour)
    axis.set_xticks(np.arange(len(names)), names, fontsize=8)
    axis.set(
        ylabel="recovery time [s]", title=f"held-out pushes: push end to stiffness >= {RECOVERED:g} K_p,max"
    )
    axis.legend(fontsize=8, loc="upper right")
