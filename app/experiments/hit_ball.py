"""Hit a ball (thesis sec. 4.4.4, fig. 4.8/4.9): success against the number of samples in MuJoCo.

The humanoid's right hand hits a ball of 5 cm radius (the thesis's) on a 2.6 x 2.0 m table with
borders; the ball rolls, may bounce off the borders, and stops (:mod:`app.sim.rollout`). Task
parameter: where the ball stops. Demonstrations are quintic hand paths (x, y) from the hand's
start to the ball with a random end (hitting) velocity, each rolled out, its query replaced by
where the ball actually stopped, as in the thesis author's code. Success = the ball stops within
10 cm of the target (18 cm, the author's radius, reported beside). Every check is a real rollout.

Targets ("100 new ball locations", the thesis): drawn uniformly over the reachable table area.
A point is reachable when one of ``n_reference`` reference hits, drawn like the demonstrations
but from their own seed, stopped within 10 cm of it: a hit of the demonstrated kind is known to
succeed there. (The stops pile up along the borders and at the far end, so a convex hull would
count the middle of the table, where few balls stop; discs of the success radius do not.)
Candidates uniform over the table (the ball's centre stays a radius inside the borders) are kept
when reachable. The test and validation targets come from two more seeds; the results give the
share of each within 10 cm of a training stop.

Methods: the entropy MDN (K = 3, weight 50) with its own samples; GPR, SVR and the nearest
demonstration (the weights of the training demonstration with the nearest query) as means with
samples from N(mean, Sigma); the straight line (zero shape weights, mode only); and a uniform
baseline over the demonstrated range of each weight. The models see the weights in cm (x 100,
as the author's code did for this task), the unit of Sigma. Sigma is swept over 0.01 (the
thesis's, a 1 mm std), 0.1, 1, 10 and 100 cm^2 times I and each weight's demonstrated variance; each
baseline takes the Sigma with the best validation success at ``max_samples`` samples (ties: the
best mean over the curve), and its test figures are at that Sigma. All Sigmas see the same
standard-normal draws, so the sweep compares Sigmas rather than luck.

A full run with the four Sigmas up to 10 cm^2 was 11,850 rollouts (the sweep 6,000, the test
5,500; repeated weight vectors are rolled out once): 2,180 s of CPU; 47 min on 2 cores shared
with other jobs (load 4-6), about 18 min on 2 idle cores (estimated from the CPU time). GPR and
SVR chose the top of that grid, so the grid now goes on to 100 cm^2 (1,200 rollouts more).

Measured with the grid up to 10 cm^2 (seed 0, full settings, 2 workers): 51% of the table is reachable; 33% of the test
targets lie within 10 cm of a training stop. Success within 10 cm, mode / 1 / 5 / 10 samples:
MDN 0.21 / 0.20 / 0.47 / 0.57, nearest demonstration 0.33 / 0.26 / 0.45 / 0.54 (Sigma 0.1 cm^2),
SVR 0.08 / 0.06 / 0.18 / 0.27 and GPR 0.11 / 0.06 / 0.19 / 0.24 (both Sigma 10 cm^2, the top
of the grid), uniform (samples only) 0.02 / 0.05 / 0.07, straight line (mode only) 0.00. The
MDN beats GPR, SVR and uniform at every sample count but not the nearest demonstration: its mode
is below it (5 of its 100 mode paths miss the ball) and it leads only from 5 samples on. On
validation the thesis's Sigma = 0.01 I gave SVR 0.23 and GPR 0.12 at 10 samples, their chosen
Sigma 0.30 and 0.40.
"""

from __future__ import annotations

import os
from collections.abc import Callable
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

from app.experiments.report import Advance, ProgressCallback, Report, one_torch_thread, progress_bar
from app.sim.rollout import HitBallSetup, HitBallSim, rollout_many
from vmp.generalize import Generalizer
from vmp.generalize.mdn import MDN
from vmp.generalize.reference import NearestDemonstration, ZeroWeights
from vmp.generalize.regression import GaussianProcess, SupportVectorRegression

MDN_NAME, NEAREST, STRAIGHT = "MDN entropy", "nearest demonstration", "straight line (zero weights)"
#: Baselines whose Sigma is chosen on the validation targets.
SWEPT = ("SVR", "GPR", NEAREST)
#: Methods with a mode row, and methods with sample rows.
MODE_METHODS = (MDN_NAME, *SWEPT, STRAIGHT)
SAMPLED = (MDN_NAME, *SWEPT, "uniform")
#: Components of the entropy MDN.
N_COMPONENTS = 3
#: Sigma candidates in [cm^2] (times I); the sweep adds each weight's demonstrated variance.
SIGMAS = (0.01, 0.1, 1.0, 10.0, 100.0)
DEMO_VARIANCE = "demonstrated variance"
#: Success radii in [m]: the thesis's, and the author's code's.
RADIUS, AUTHOR_RADIUS = 0.10, 0.18
#: Mode success of the MDN in the thesis (sec. 4.4.4: "around 15%").
THESIS_MODE = {MDN_NAME: 0.15}
#: Success with 10 samples in the thesis author's code (50 demonstrations, 0.18 m radius).
AUTHOR_TEN = {MDN_NAME: 0.47, "SVR": 0.34, "GPR": 0.27, "uniform": 0.12}
#: Factor from weights in [m] to the units the models train on, [cm], as the author's code.
WEIGHT_SCALE = 100.0
#: Table top in world (x, y) [m]: x from 0.35 to 2.95, y from -1.0 to 1.0.
TABLE = ((0.35, 2.95), (-1.0, 1.0))


@dataclass(frozen=True)
class Settings:
    """Sizes of one run.

    Attributes:
        n_train: Training demonstrations (the thesis: 50).
        n_reference: Reference hits that define the reachable area (not trained on).
        n_validation: Validation targets, on which each baseline's Sigma is chosen.
        n_test: Test targets (the thesis: 100).
        max_samples: Largest number of samples per target.
        n_steps: MDN training steps.
        speed: (low, high) hitting speed in [m/s] of the demonstrations; fast hits bounce off
            the borders, so one stop is reached by several hits (the modes).
        angle: Largest angle in [rad] of the hitting direction from the +x axis.
        workers: Local rollout processes (a Ray backend uses its cluster instead).
    """

    n_train: int = 50
    n_reference: int = 300
    n_validation: int = 40
    n_test: int = 100
    max_samples: int = 10
    n_steps: int = 3000
    speed: tuple[float, float] = (0.1, 1.2)
    angle: float = 1.2
    workers: int = min(2, os.cpu_count() or 1)

    def n_rollouts(self) -> int:
        """Rollouts of a run: demonstrations, reference hits, the Sigma sweep and the test."""
        sweep = len(SWEPT) * (len(SIGMAS) + 1) * self.n_validation * self.max_samples
        test = len(MODE_METHODS) * self.n_test + len(SAMPLED) * self.n_test * self.max_samples
        return self.n_train + self.n_reference + sweep + test


FULL = Settings()
QUICK = Settings(n_train=10, n_reference=16, n_validation=2, n_test=4, max_samples=2, n_steps=300)


def quintic_demos(
    setup: HitBallSetup, ball: np.ndarray, n: int, settings: Settings, rng: np.random.Generator
) -> tuple[list[tuple[np.ndarray, np.ndarray]], np.ndarray]:
    """Quintic hand paths from the start to the ball, at rest at the start, with a random end velocity.

    Returns:
        The demonstrations as (t (200,), y (200, 2)) pairs, and their (n, 2) end velocities.
    """
    speed = rng.uniform(*settings.speed, n)
    angle = rng.uniform(-settings.angle, settings.angle, n)
    velocities = speed[:, None] * np.column_stack([np.cos(angle), np.sin(angle)])
    t = np.linspace(0.0, setup.duration, 200)
    s = (t / setup.duration)[:, None]
    start = np.asarray(setup.hand_start)
    # p(s) = a3 s^3 + a4 s^4 + a5 s^5: p(1) = goal - start, p'(1) = v T, p''(1) = 0.
    conditions = np.array([[1.0, 1.0, 1.0], [3.0, 4.0, 5.0], [6.0, 12.0, 20.0]])
    demos = []
    for v in velocities:
        a = np.linalg.solve(conditions, np.stack([ball - start, v * setup.duration, np.zeros(2)]))
        demos.append((t, start + s**3 * a[0] + s**4 * a[1] + s**5 * a[2]))
    return demos, velocities


def nearest_distance(points: np.ndarray, stops: np.ndarray) -> np.ndarray:
    """(m,) distance in [m] from each of (m, 2) points to the nearest of (n, 2) stops."""
    return np.linalg.norm(points[:, None, :] - stops[None, :, :], axis=-1).min(axis=1)


def reachable_targets(
    reference: np.ndarray, n: int, ball_radius: float, rng: np.random.Generator, batch: int = 1000
) -> tuple[np.ndarray, float]:
    """Targets uniform over the reachable table area (see the module docstring).

    Args:
        reference: (R, 2) stops in [m] of the reference hits.
        n: Number of targets.
        ball_radius: Radius in [m] of the ball; its centre stays this far inside the borders.
        rng: Source of the candidates.
        batch: Candidates drawn at a time.

    Returns:
        (n, 2) targets in [m], and the share of the table's candidates that were reachable.
    """
    (x0, x1), (y0, y1) = TABLE
    low = np.array([x0 + ball_radius, y0 + ball_radius])
    high = np.array([x1 - ball_radius, y1 - ball_radius])
    kept, drawn = [], 0
    while sum(len(k) for k in kept) < n:
        candidates = rng.uniform(low, high, (batch, 2))
        drawn += batch
        kept.append(candidates[nearest_distance(candidates, reference) < RADIUS])
    targets = np.concatenate(kept)
    return targets[:n], len(targets) / drawn


def build_models(settings: Settings, seed: int) -> dict[str, Generalizer]:
    """The trained methods; the baselines' own variances go unused (Sigma is swept here)."""
    return {
        MDN_NAME: MDN(n_components=N_COMPONENTS, entropy_weight=50.0, n_steps=settings.n_steps, seed=seed),
        "SVR": SupportVectorRegression(),
        "GPR": GaussianProcess(),
        NEAREST: NearestDemonstration(),
        STRAIGHT: ZeroWeights(),
    }


def _fit(models: dict[str, Generalizer], queries: np.ndarray, weights: np.ndarray) -> None:
    with one_torch_thread():
        for model in models.values():
            model.fit(queries, weights)


def sigma_candidates(weights_cm: np.ndarray) -> dict[str, np.ndarray]:
    """The swept diagonals of Sigma, (D,) each in [cm^2], by label, for (n, D) weights in [cm]."""
    candidates = {f"{sigma:g} cm^2": np.full(weights_cm.shape[1], sigma) for sigma in SIGMAS}
    candidates[DEMO_VARIANCE] = weights_cm.var(axis=0)
    return candidates


def gaussian_samples(mean: np.ndarray, variance: np.ndarray, normal: np.ndarray) -> np.ndarray:
    """(m, S, D) samples of N(mean, diag(variance)) from (m, S, D) standard-normal draws."""
    return mean[:, None, :] + np.sqrt(variance) * normal


def best_sigma(curves: dict[str, list[float]]) -> str:
    """The label whose success curve is best at its last sample count (ties: best mean, then first)."""
    return max(curves, key=lambda label: (curves[label][-1], float(np.mean(curves[label]))))


def _success(distances: np.ndarray, radius: float) -> np.ndarray:
    """(S,) share of targets with a stop within ``radius`` among the first s samples (m, S)."""
    return np.cumsum(distances < radius, axis=1).astype(bool).mean(axis=0)


def rollouts(weights: np.ndarray, setup: HitBallSetup, workers: int, advance: Advance) -> np.ndarray:
    """(..., 2) stops for (..., D) weights in [m]; each distinct row is rolled out once (deterministic)."""
    flat = weights.reshape(-1, weights.shape[-1])
    distinct, inverse = np.unique(flat, axis=0, return_inverse=True)
    stops = rollout_many(distinct, setup, workers, advance)
    advance(len(flat) - len(distinct))
    return stops[inverse.reshape(-1)].reshape(*weights.shape[:-1], 2)


#: Rolls out (..., D) weights in [cm] and returns the (..., 2) stops in [m].
Roll = Callable[[np.ndarray], np.ndarray]


def _sigma_sweep(
    models: dict[str, Generalizer],
    targets: np.ndarray,
    sigmas: dict[str, np.ndarray],
    normal: np.ndarray,
    roll: Roll,
) -> dict[str, dict[str, list[float]]]:
    """(S,) success curve at every (V, 2) validation target for each swept baseline and Sigma.

    ``normal`` (V, S, D) standard-normal draws are shared by all Sigmas and baselines.
    """
    weights = np.stack(
        [
            [
                gaussian_samples(models[name].most_probable(targets), sigma, normal)
                for sigma in sigmas.values()
            ]
            for name in SWEPT
        ]
    )  # (baselines, Sigmas, V, S, D) in [cm]
    distance = np.linalg.norm(roll(weights) - targets[:, None], axis=-1)  # (baselines, Sigmas, V, S)
    return {
        name: {label: _success(distance[i, j], RADIUS).tolist() for j, label in enumerate(sigmas)}
        for i, name in enumerate(SWEPT)
    }


def _test_weights(
    models: dict[str, Generalizer],
    targets: np.ndarray,
    sigmas: dict[str, np.ndarray],
    uniform: tuple[np.ndarray, np.ndarray],
    n_samples: int,
    rng: np.random.Generator,
) -> tuple[np.ndarray, np.ndarray]:
    """(MODE_METHODS, m, D) modes and (SAMPLED, m, S, D) samples in [cm] at (m, 2) targets.

    ``sigmas`` holds each swept baseline's chosen diagonal, ``uniform`` the (D,) bounds in [cm].
    """
    m, d = len(targets), len(uniform[0])
    modes = {name: models[name].most_probable(targets) for name in MODE_METHODS}
    normal = rng.standard_normal((m, n_samples, d))
    samples = [
        models[MDN_NAME].sample(targets, n_samples, rng),
        *(gaussian_samples(modes[name], sigmas[name], normal) for name in SWEPT),
        rng.uniform(*uniform, (m, n_samples, d)),
    ]
    return np.stack(list(modes.values())), np.stack(samples)


@dataclass(frozen=True)
class Demonstrated:
    """A run's rolled-out demonstrations and its targets.

    Attributes:
        train_q: (n_train, 2) where the training demonstrations' balls stopped [m] (their queries).
        train_w: (n_train, D) their weights [cm].
        velocities: (n_train, 2) their end velocities [m/s].
        reference: (n_reference, 2) where the reference hits stopped [m].
        validation_q: (n_validation, 2) validation targets [m].
        test_q: (n_test, 2) test targets [m].
        reachable_share: Share of the table that is reachable.
    """

    train_q: np.ndarray
    train_w: np.ndarray
    velocities: np.ndarray
    reference: np.ndarray
    validation_q: np.ndarray
    test_q: np.ndarray
    reachable_share: float


def demonstrated(
    seed: int, settings: Settings, sim: HitBallSim, roll: Roll
) -> tuple[Demonstrated, np.random.Generator]:
    """The demonstrations and targets of seed ``seed`` (every experiment on hit-ball shares them),
    rolled out by ``roll``, and the generator of the run's samples."""
    streams = np.random.SeedSequence(seed).spawn(5)
    demo_rng, reference_rng, validation_rng, test_rng, sample_rng = map(np.random.default_rng, streams)
    setup = sim.setup
    demos, velocities = quintic_demos(setup, sim.ball_start, settings.n_train, settings, demo_rng)
    references, _ = quintic_demos(setup, sim.ball_start, settings.n_reference, settings, reference_rng)
    weights = WEIGHT_SCALE * sim.vmp.demo_weights(demos + references)  # (n_train + n_reference, 2 N) [cm]
    stops = roll(weights)
    reference = stops[settings.n_train :]
    validation_q, _ = reachable_targets(reference, settings.n_validation, sim.ball_radius, validation_rng)
    test_q, reachable_share = reachable_targets(reference, settings.n_test, sim.ball_radius, test_rng)
    data = Demonstrated(
        stops[: settings.n_train],
        weights[: settings.n_train],
        velocities,
        reference,
        validation_q,
        test_q,
        reachable_share,
    )
    return data, sample_rng


def run(seed: int, out: Path, quick: bool, progress: ProgressCallback | None = None) -> Report:
    """Run the experiment; ``out`` is where the caller writes results.json and plot.png."""
    settings = QUICK if quick else FULL
    setup = HitBallSetup()
    sim = HitBallSim(setup)
    s = settings.max_samples
    with progress_bar("hit-ball rollouts", settings.n_rollouts(), progress) as advance:

        def roll(weights_cm: np.ndarray) -> np.ndarray:
            return rollouts(weights_cm / WEIGHT_SCALE, setup, settings.workers, advance)

        data, sample_rng = demonstrated(seed, settings, sim, roll)
        train_q, train_w, reference, velocities = data.train_q, data.train_w, data.reference, data.velocities
        validation_q, test_q, reachable_share = data.validation_q, data.test_q, data.reachable_share
        models = build_models(settings, seed)
        _fit(models, train_q, train_w)
        sigmas = sigma_candidates(train_w)
        normal = sample_rng.standard_normal((settings.n_validation, s, train_w.shape[1]))
        sweep = _sigma_sweep(models, validation_q, sigmas, normal, roll)
        chosen = {name: best_sigma(sweep[name]) for name in SWEPT}
        uniform = (train_w.min(axis=0), train_w.max(axis=0))
        modes, samples = _test_weights(
            models, test_q, {name: sigmas[chosen[name]] for name in SWEPT}, uniform, s, sample_rng
        )
        mode_stops, sample_stops = roll(modes), roll(samples)
    mode_distance = np.linalg.norm(mode_stops - test_q, axis=-1)  # (methods, m)
    sample_distance = np.linalg.norm(sample_stops - test_q[:, None], axis=-1)  # (methods, m, S)
    curves = {
        name: {f"{r:.2f} m": _success(sample_distance[i], r).tolist() for r in (RADIUS, AUTHOR_RADIUS)}
        for i, name in enumerate(SAMPLED)
    }
    near_train = {
        "test": float(np.mean(nearest_distance(test_q, train_q) < RADIUS)),
        "validation": float(np.mean(nearest_distance(validation_q, train_q) < RADIUS)),
    }
    ordered = all(
        curves[MDN_NAME]["0.10 m"][k] >= max(curves[b]["0.10 m"][k] for b in SAMPLED[1:]) for k in range(s)
    )
    report = Report("hit-ball", seed, quick)
    report.data = {
        "settings": asdict(settings),
        "setup": asdict(setup),
        "ball_radius": sim.ball_radius,
        "targets": {
            "test": test_q.tolist(),
            "validation": validation_q.tolist(),
            "reachable_share_of_table": reachable_share,
            "share_within_10cm_of_a_training_stop": near_train,
        },
        "reference_stops": reference.tolist(),
        "sigma_sweep": {
            "candidates_cm2": {label: sigma.tolist() for label, sigma in sigmas.items()},
            "validation_success_by_samples": sweep,
            "chosen": chosen,
        },
        "success_by_samples": curves,
        "success_mode": {name: (mode_distance[i] < RADIUS).tolist() for i, name in enumerate(MODE_METHODS)},
        "success_mode_wide": {
            name: float(np.mean(mode_distance[i] < AUTHOR_RADIUS)) for i, name in enumerate(MODE_METHODS)
        },
        "mode_stops": {name: mode_stops[i].tolist() for i, name in enumerate(MODE_METHODS)},
        "mean_distance": {
            "mode": {name: float(mode_distance[i].mean()) for i, name in enumerate(MODE_METHODS)},
            "first_sample": {name: float(sample_distance[i, :, 0].mean()) for i, name in enumerate(SAMPLED)},
        },
        "mdn_above_all_baselines": ordered,
        "demonstrations": {
            "end_velocity": velocities.tolist(),
            "stops": train_q.tolist(),
            "weight_std_cm": float(train_w.std(axis=0).mean()),
            "weight_range_cm": [float(train_w.min()), float(train_w.max())],
        },
    }
    _add_rows(report, s)
    report.notes = _notes(report.data)
    report.figure = _figure(train_q, reference, test_q, mode_stops[0], curves, mode_distance, sweep, chosen)
    return report


def _add_rows(report: Report, max_samples: int) -> None:
    """The results table, from ``report.data``: target shares, mode rows, sample rows."""
    data = report.data
    targets, chosen = data["targets"], data["sigma_sweep"]["chosen"]
    report.add(
        "test targets",
        "share within 10 cm of a training stop",
        targets["share_within_10cm_of_a_training_stop"]["test"],
        note=f"uniform over the reachable area ({targets['reachable_share_of_table']:.0%} of the table)",
    )
    for name in MODE_METHODS:
        success = float(np.mean(data["success_mode"][name]))
        wide = f"{data['success_mode_wide'][name]:.2f} within 18 cm"
        report.add(name, "success rate (mode)", success, THESIS_MODE.get(name), wide)
    for name in SAMPLED:
        curves = data["success_by_samples"][name]
        for samples in sorted({1, (max_samples + 1) // 2, max_samples}):
            note = f"{curves[f'{AUTHOR_RADIUS:.2f} m'][samples - 1]:.2f} within 18 cm"
            if name in chosen:
                note += f"; Sigma {chosen[name]} (validation)"
            author = AUTHOR_TEN.get(name) if samples == 10 else None
            if author is not None:
                note += "; author column: 18 cm"
            report.add(
                name, f"success rate ({samples} samples)", curves["0.10 m"][samples - 1], None, note, author
            )


def _notes(data: dict[str, Any]) -> list[str]:
    settings, targets = data["settings"], data["targets"]
    chosen = ", ".join(f"{name} {label}" for name, label in data["sigma_sweep"]["chosen"].items())
    return [
        "Demonstrations are seeded random quintic hitting motions rolled out in MuJoCo (the thesis's were "
        "drawn by a person); the query of each is where its ball actually stopped.",
        f"{settings['n_train']} training demonstrations; {settings['n_test']} test and "
        f"{settings['n_validation']} validation targets uniform over the area where one of "
        f"{settings['n_reference']} reference hits stopped within 10 cm "
        f"({targets['reachable_share_of_table']:.0%} of the table); "
        f"{targets['share_within_10cm_of_a_training_stop']['test']:.0%} of the test targets lie within 10 cm of "
        "a training stop. Success within 10 cm.",
        "Models trained on weights in cm (x100, as the author's code); GPR, SVR and nearest-demonstration "
        "samples from N(mean, Sigma), Sigma chosen on the validation targets among 0.01-10 cm^2 I and each "
        f"weight's demonstrated variance: {chosen}.",
        f"MDN at or above every sampled baseline at every sample count (10 cm): {data['mdn_above_all_baselines']}.",
    ]


def _figure(
    train_q: np.ndarray,
    reference: np.ndarray,
    test_q: np.ndarray,
    mdn_stops: np.ndarray,
    curves: dict[str, dict[str, list[float]]],
    mode_distance: np.ndarray,
    sweep: dict[str, dict[str, list[float]]],
    chosen: dict[str, str],
) -> plt.Figure:
    """Success against samples (fig. 4.9), the Sigma sweep, and the table with the MDN's mode stops."""
    figure, (left, middle, right) = plt.subplots(1, 3, figsize=(19, 5.5))
    colours = {
        MDN_NAME: "tab:green",
        "SVR": "tab:purple",
        "GPR": "tab:blue",
        NEAREST: "tab:orange",
        STRAIGHT: "tab:brown",
        "uniform": "tab:grey",
    }
    for name in SAMPLED:
        for radius, style in ((RADIUS, "o-"), (AUTHOR_RADIUS, ":")):
            curve = curves[name][f"{radius:.2f} m"]
            label = name if radius == RADIUS else None
            left.plot(np.arange(1, len(curve) + 1), curve, style, color=colours[name], label=label)
        if name in AUTHOR_TEN:
            left.plot(10, AUTHOR_TEN[name], "x", color=colours[name], ms=9)
    for i, name in enumerate(MODE_METHODS):
        label = f"{name}, mode" if name == STRAIGHT else None
        left.axhline(
            float(np.mean(mode_distance[i] < RADIUS)), color=colours[name], ls="--", lw=0.8, label=label
        )
    left.plot(
        1, THESIS_MODE[MDN_NAME], "s", color=colours[MDN_NAME], mfc="none", ms=9, label="thesis, MDN mode"
    )
    left.set(
        xlabel="samples per target",
        ylabel="success rate (test)",
        ylim=(0, 1),
        title="solid: 10 cm, dotted: 18 cm, dashed: mode; x: author's code (18 cm)",
    )
    left.title.set_fontsize(9)
    left.legend(fontsize=8, loc="upper center", bbox_to_anchor=(0.5, -0.12), ncol=3)
    for name in SWEPT:
        labels = list(sweep[name])
        middle.plot(
            range(len(labels)), [sweep[name][k][-1] for k in labels], "o-", color=colours[name], label=name
        )
        j = labels.index(chosen[name])
        middle.plot(j, sweep[name][chosen[name]][-1], "*", color=colours[name], ms=14)
    middle.set_xticks(range(len(labels)), [k.replace(" ", "\n", 1) for k in labels], fontsize=8)
    middle.set(ylim=(0, 1), ylabel="validation success, most samples", title="Sigma sweep (star: chosen)")
    middle.legend(fontsize=8)
    (x0, x1), (y0, y1) = TABLE
    right.plot([x0, x1, x1, x0, x0], [y0, y0, y1, y1, y0], color="saddlebrown", lw=3)
    right.plot(reference[:, 0], reference[:, 1], ".", color="lightgrey", ms=3, label="reference stops")
    right.plot(train_q[:, 0], train_q[:, 1], ".", color="k", label="training stops")
    right.plot(test_q[:, 0], test_q[:, 1], "o", mfc="none", color="k", label="test targets")
    for target, stop in zip(test_q, mdn_stops, strict=True):
        hit = np.linalg.norm(stop - target) < RADIUS
        right.plot(
            [target[0], stop[0]], [target[1], stop[1]], "-", color="tab:green" if hit else "tab:red", lw=0.8
        )
    right.plot(mdn_stops[:, 0], mdn_stops[:, 1], "x", color="tab:green", label="MDN mode stops")
    right.set(aspect="equal", xlabel="x [m]", ylabel="y [m]", title="table from above")
    right.legend(fontsize=8, loc="upper right")
    figure.tight_layout()
    return figure
