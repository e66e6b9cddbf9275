"""Hit a ball (thesis sec. 4.4.4, fig. 4.8/4.9): success against the number of samples in MuJoCo.

The humanoid's right hand hits a 5 cm ball on a 2.6 x 2.0 m table with borders; the ball rolls,
may bounce off the borders, and stops (:mod:`app.sim.rollout`). Task parameter: where the ball
stops. Demonstrations are quintic hand paths (x, y) from the hand's start to the ball with a
random end (hitting) velocity, each rolled out, its query replaced by where the ball actually
stopped, as in the thesis author's code. The first ``n_train`` demonstrations train the models,
the stops of the remaining ``n_test`` are the test targets (reachable by construction). Success =
the ball stops within 10 cm of the target (18 cm, the author's radius, reported beside). Every
check is a real rollout. Methods: the entropy MDN (K = 3, weight 50), GPR and SVR means with
samples from N(mean, 0.01 I), and a uniform baseline over the demonstrated range of each weight.
The models see the weights in cm (x 100, as the author's code did for this task), which is also
the unit of the baselines' 0.01 I.

Measured (seed 0, full settings, 2 workers, 436 s): success within 10 cm with 1 / 5 / 10 samples
MDN 0.48 / 0.66 / 0.70 (mode 0.56), SVR 0.34 / 0.37 / 0.39, GPR 0.34 / 0.36 / 0.36, uniform
0.04 / 0.11 / 0.16; the MDN is above every baseline at every sample count.
"""

from __future__ import annotations

import os
from dataclasses import asdict, dataclass
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np
import torch

from app.experiments.report import ProgressCallback, Report, progress_bar
from app.sim.rollout import HitBallSetup, HitBallSim, rollout_many
from vmp.generalize import Generalizer
from vmp.generalize.mdn import MDN
from vmp.generalize.regression import GaussianProcess, SupportVectorRegression

METHODS = ("MDN entropy", "SVR", "GPR", "uniform")
MODELS = METHODS[:3]
#: Success radii in [m]: the thesis's, and the author's code's.
RADIUS, AUTHOR_RADIUS = 0.10, 0.18
#: Mode success of the MDN in the thesis (fig. 4.9).
THESIS_MODE = {"MDN entropy": 0.15}
#: Success with 10 samples in the thesis author's code (50 demonstrations, 0.18 m radius).
AUTHOR_TEN = {"MDN entropy": 0.47, "SVR": 0.34, "GPR": 0.27, "uniform": 0.12}
#: Factor from weights in [m] to the units the models train on, [cm], as the author's code; the
#: baselines' Sigma = 0.01 I is in these units (std 1 mm; in metres it is 4x the demos' spread).
WEIGHT_SCALE = 100.0
#: Table top in world (x, y) [m]: x from 0.35 to 2.95, y from -1.0 to 1.0.
TABLE = ((0.35, 2.95), (-1.0, 1.0))


@dataclass(frozen=True)
class Settings:
    """Sizes of one run.

    Attributes:
        n_train: Training demonstrations (the thesis: 50).
        n_test: Test targets (the thesis: 100).
        max_samples: Largest number of samples per target.
        n_steps: MDN training steps.
        speed: (low, high) hitting speed in [m/s] of the demonstrations; up to 1.2 m/s many
            balls bounce off the borders, so one stop is reached by several hits (the modes).
        angle: Largest angle in [rad] of the hitting direction from the +x axis.
        workers: Rollout processes.
    """

    n_train: int = 50
    n_test: int = 100
    max_samples: int = 10
    n_steps: int = 3000
    speed: tuple[float, float] = (0.1, 1.2)
    angle: float = 1.2
    workers: int = min(2, os.cpu_count() or 1)


FULL = Settings()
QUICK = Settings(n_train=10, n_test=4, max_samples=2, n_steps=300)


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


def _models(settings: Settings, seed: int) -> dict[str, Generalizer]:
    return {
        "MDN entropy": MDN(n_components=3, entropy_weight=50.0, n_steps=settings.n_steps, seed=seed),
        "SVR": SupportVectorRegression(variance=0.01),
        "GPR": GaussianProcess(variance=0.01),
    }


def _success(distances: np.ndarray, radius: float) -> np.ndarray:
    """(S,) share of targets with a stop within ``radius`` among the first s samples (m, S)."""
    return np.cumsum(distances < radius, axis=1).astype(bool).mean(axis=0)


def run(seed: int, out: Path, quick: bool, progress: ProgressCallback | None = None) -> Report:
    """Run the experiment; ``out`` is where the caller writes results.json and plot.png."""
    settings = QUICK if quick else FULL
    setup = HitBallSetup()
    sim = HitBallSim(setup)
    rng = np.random.default_rng(seed)
    n_demos = settings.n_train + settings.n_test
    demos, velocities = quintic_demos(setup, sim.ball_start, n_demos, settings, rng)
    weights = sim.vmp.demo_weights(demos)  # (n_demos, 2 N)
    m, s = settings.n_test, settings.max_samples
    n_eval = len(MODELS) * m + len(METHODS) * m * s
    with progress_bar("hit-ball rollouts", n_demos + n_eval, progress) as advance:
        stops = rollout_many(weights, setup, settings.workers, advance)
        train_q, train_w = stops[: settings.n_train], weights[: settings.n_train]
        test_q = stops[settings.n_train :]
        threads = torch.get_num_threads()
        torch.set_num_threads(1)  # small full-batch networks: one thread is fastest
        try:
            models = {
                name: model.fit(train_q, WEIGHT_SCALE * train_w)
                for name, model in _models(settings, seed).items()
            }
        finally:
            torch.set_num_threads(threads)
        low, high = train_w.min(axis=0), train_w.max(axis=0)
        candidates = [models[name].most_probable(test_q) / WEIGHT_SCALE for name in MODELS]
        candidates += [
            models[name].sample(test_q, s, rng).reshape(m * s, -1) / WEIGHT_SCALE for name in MODELS
        ]
        candidates.append(rng.uniform(low, high, (m * s, len(low))))
        eval_stops = rollout_many(np.concatenate(candidates), setup, settings.workers, advance)
    mode_stops = eval_stops[: len(MODELS) * m].reshape(len(MODELS), m, 2)
    sample_stops = eval_stops[len(MODELS) * m :].reshape(len(METHODS), m, s, 2)
    mode_distance = np.linalg.norm(mode_stops - test_q, axis=-1)  # (models, m)
    sample_distance = np.linalg.norm(sample_stops - test_q[:, None], axis=-1)  # (methods, m, S)
    report = Report("hit-ball", seed, quick)
    curves: dict[str, dict[str, list[float]]] = {}
    for i, name in enumerate(METHODS):
        curves[name] = {
            f"{radius:.2f} m": _success(sample_distance[i], radius).tolist()
            for radius in (RADIUS, AUTHOR_RADIUS)
        }
        if name in MODELS:
            report.add(
                name,
                "success rate (mode)",
                float(np.mean(mode_distance[i] < RADIUS)),
                THESIS_MODE.get(name),
                f"{np.mean(mode_distance[i] < AUTHOR_RADIUS):.2f} within 18 cm",
            )
        for samples in sorted({1, (s + 1) // 2, s}):
            value = curves[name][f"{RADIUS:.2f} m"][samples - 1]
            wide = curves[name][f"{AUTHOR_RADIUS:.2f} m"][samples - 1]
            thesis = AUTHOR_TEN.get(name) if samples == 10 else None
            note = f"{wide:.2f} within 18 cm" + ("; thesis column: author's code, 18 cm" if thesis else "")
            report.add(name, f"success rate ({samples} samples)", value, thesis, note)
    ordered = all(
        curves["MDN entropy"]["0.10 m"][k] >= max(curves[b]["0.10 m"][k] for b in METHODS[1:])
        for k in range(s)
    )
    report.data = {
        "settings": asdict(settings),
        "setup": asdict(setup),
        "success_by_samples": curves,
        "success_mode": {name: (mode_distance[i] < RADIUS).tolist() for i, name in enumerate(MODELS)},
        "mode_stops": {name: mode_stops[i].tolist() for i, name in enumerate(MODELS)},
        "mean_distance": {
            "mode": {name: float(mode_distance[i].mean()) for i, name in enumerate(MODELS)},
            "first_sample": {name: float(sample_distance[i, :, 0].mean()) for i, name in enumerate(METHODS)},
        },
        "mdn_above_all_baselines": ordered,
        "demonstrations": {
            "end_velocity": velocities.tolist(),
            "stops": stops.tolist(),
            "weight_std": float(weights.std(axis=0).mean()),
            "weight_range": [float(low.min()), float(high.max())],
        },
    }
    report.notes = [
        "Demonstrations are seeded random quintic hitting motions rolled out in MuJoCo (the thesis's were "
        "drawn by a person); the query of each is where its ball actually stopped.",
        f"{settings.n_train} training demonstrations, {settings.n_test} test targets (stops of held-out "
        "demonstrations), success within 10 cm; models trained on weights in cm (x100, as the author's code), GPR/SVR "
        "samples from N(mean, 0.01 I) in those units.",
        f"MDN at or above every baseline at every sample count (10 cm): {ordered}.",
    ]
    report.figure = _figure(train_q, test_q, mode_stops[0], curves, mode_distance)
    return report


def _figure(
    train_q: np.ndarray,
    test_q: np.ndarray,
    mdn_stops: np.ndarray,
    curves: dict[str, dict[str, list[float]]],
    mode_distance: np.ndarray,
) -> plt.Figure:
    """Success against samples (fig. 4.9) and the table seen from above with the MDN's mode stops."""
    figure, (left, right) = plt.subplots(1, 2, figsize=(13, 5.5))
    colours = ("tab:green", "tab:purple", "tab:blue", "tab:grey")
    for name, colour in zip(METHODS, colours, strict=True):
        for radius, style in ((RADIUS, "o-"), (AUTHOR_RADIUS, ":")):
            curve = curves[name][f"{radius:.2f} m"]
            label = name if radius == RADIUS else None
            left.plot(np.arange(1, len(curve) + 1), curve, style, color=colour, label=label)
        if name in AUTHOR_TEN:
            left.plot(10, AUTHOR_TEN[name], "x", color=colour, ms=9)
        if name in MODELS:
            left.axhline(
                float(np.mean(mode_distance[MODELS.index(name)] < RADIUS)), color=colour, ls="--", lw=0.8
            )
    left.plot(
        1, THESIS_MODE["MDN entropy"], "s", color="tab:green", mfc="none", ms=9, label="thesis, MDN mode"
    )
    left.set(
        xlabel="samples per target",
        ylabel="success rate",
        ylim=(0, 1),
        title="solid: 10 cm, dotted: 18 cm, dashed: mode; x: author's code (18 cm)",
    )
    left.title.set_fontsize(9)
    left.legend(fontsize=8, loc="upper center", bbox_to_anchor=(0.5, -0.12), ncol=3)
    (x0, x1), (y0, y1) = TABLE
    right.plot([x0, x1, x1, x0, x0], [y0, y0, y1, y1, y0], color="saddlebrown", lw=3)
    right.plot(train_q[:, 0], train_q[:, 1], ".", color="grey", label="training stops")
    right.plot(test_q[:, 0], test_q[:, 1], "o", mfc="none", color="k", label="targets")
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
