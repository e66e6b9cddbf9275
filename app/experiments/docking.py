"""Docking (thesis sec. 4.4.3, fig. 4.7): success against the number of samples, NLL vs entropy MDN.

A path leaves a U-shaped start station through its opening and enters the goal station through
its opening; start heading, goal position and goal heading are random. Success = both ends
within 1.0 of the docking points (deep in the U, 0.75 before the back wall) and no wall touched.
Each model is scored by its most probable mode and by drawing 1..10 samples per query (success
if any succeeds), on held-out demonstrated tasks, averaged over several training sets of 50 (the
author's code) and 100 (the thesis) demonstrations. Two references show what learning adds:
the nearest demonstration (its weights copied) and the straight line (zero shape weights), both
sampled with the GPR's Sigma = 0.01 I. The demonstrations come from the seeded demonstrator of
:mod:`vmp.datasets.docking` (left or right round each station, aimed up to 0.3 rad off the
station's axis), not from a person as in the thesis.

Measured (full size: 5 sets per size, 100 held-out tasks, 3000 MDN steps; seed 0, 354 s wall on
2 shared cores): mode success at 100 demonstrations MDN NLL 0.71, MDN NLL+entropy 0.68 (thesis
0.29), GPR 0.70, nearest demonstration 0.22, straight line 0.02; with 10 samples 0.82 / 0.85 /
0.73 / 0.32 / 0.03. At 50 demonstrations with 10 samples MDN NLL 0.70, MDN NLL+entropy 0.67,
GPR 0.65 (author's code 0.57 / 0.66 / 0.16), nearest 0.31. Copying the nearest demonstration
now solves fewer tasks than the thesis's MDN; the trained models stay well above the thesis's
0.29, presumably as our demonstrator's paths are a smoother function of the task than a person's.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import asdict, dataclass
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

from app.experiments.report import ProgressCallback, Report, one_torch_thread, progress_bar
from vmp import VMP
from vmp.datasets.docking import DockingCheck, DockingWorld, make_demos
from vmp.generalize import Generalizer, success_by_samples, try_samples
from vmp.generalize.mdn import MDN
from vmp.generalize.reference import NearestDemonstration, ZeroWeights
from vmp.generalize.regression import GaussianProcess

METHODS = ("MDN NLL", "MDN NLL+entropy", "GPR")
#: Reference: copy the weights of the nearest training task (standardised query distance).
NEAREST = "nearest demonstration"
#: Reference without learning: zero shape weights, the elementary trajectory's straight line.
STRAIGHT = "straight line (zero weights)"
REFERENCES = (NEAREST, STRAIGHT)
#: Variance of every weight around a point prediction when sampling (the thesis's Sigma = 0.01 I).
SIGMA = 0.01
#: Mode success of the entropy MDN in the thesis (sec. 4.4.3, 100 training demonstrations).
THESIS_MODE = {"MDN NLL+entropy": 0.29}
THESIS_SIZE = 100
#: Success with 10 samples in the thesis author's code (50 training demonstrations).
AUTHOR_TEN = {"MDN NLL": 0.57, "MDN NLL+entropy": 0.66, "GPR": 0.16}
AUTHOR_SIZE = 50


@dataclass(frozen=True)
class Settings:
    """Sizes of one run.

    Attributes:
        sizes: Demonstrations per training set (the thesis: 100; the author's code: 50).
        n_test: Held-out demonstrated tasks (the thesis: 100).
        n_sets: Training sets per size, drawn without replacement from the pool.
        n_pool: Demonstrations the training sets are drawn from.
        max_samples: Largest number of samples per query.
        n_steps: MDN training steps.
        n_kernels: VMP kernels per dimension (the author's default: 30).
    """

    sizes: tuple[int, ...] = (AUTHOR_SIZE, THESIS_SIZE)
    n_test: int = 100
    n_sets: int = 5
    n_pool: int = 500
    max_samples: int = 10
    n_steps: int = 3000
    n_kernels: int = 30


FULL = Settings()
QUICK = Settings(sizes=(30,), n_test=20, n_sets=1, n_pool=40, max_samples=3, n_steps=300)


def _models(settings: Settings, seed: int) -> dict[str, Callable[[], Generalizer]]:
    """Every row's generalizer; the point predictors sample from N(prediction, SIGMA I)."""
    return {
        "MDN NLL": lambda: MDN(entropy_weight=0.0, n_steps=settings.n_steps, seed=seed),
        "MDN NLL+entropy": lambda: MDN(n_steps=settings.n_steps, seed=seed),
        "GPR": lambda: GaussianProcess(variance=SIGMA),
        NEAREST: lambda: NearestDemonstration(variance=SIGMA),
        STRAIGHT: lambda: ZeroWeights(variance=SIGMA),
    }


def run(seed: int, out: Path, quick: bool, progress: ProgressCallback | None = None) -> Report:
    """Run the experiment; ``out`` is where the caller writes results.json and plot.png."""
    settings = QUICK if quick else FULL
    world = DockingWorld()
    rng = np.random.default_rng(seed)
    demos = make_demos(world, settings.n_pool + settings.n_test, rng)
    vmp = VMP(2, n_kernels=settings.n_kernels, elementary="linear")
    weights = vmp.demo_weights(demos.as_demos())  # (M, 2 N)
    check = DockingCheck(vmp, world)
    test_q = demos.queries[settings.n_pool :]
    names = (*METHODS, *REFERENCES)
    mode = {size: {name: [] for name in names} for size in settings.sizes}  # size -> name -> per set
    curves = {size: {name: [] for name in names} for size in settings.sizes}  # ... -> (max_samples,)
    fitted: dict[str, Generalizer] = {}
    total = len(settings.sizes) * settings.n_sets * len(names)
    with one_torch_thread():
        with progress_bar("docking", total, progress) as advance:
            for size in settings.sizes:
                for i in range(settings.n_sets):
                    rows = rng.choice(settings.n_pool, size, replace=False)
                    for name, build in _models(settings, seed + i).items():
                        model = build().fit(demos.queries[rows], weights[rows])
                        mode[size][name].append(float(check(test_q, model.most_probable(test_q)).mean()))
                        curve = success_by_samples(model, test_q, check, settings.max_samples, rng)
                        curves[size][name].append(curve.tolist())
                        fitted[name] = model
                        advance()
    report = Report("docking", seed, quick)
    for size in settings.sizes:
        for name in names:
            _add_rows(report, settings, size, name, mode[size][name], curves[size][name])
    report.data = {
        "settings": asdict(settings),
        "success_mode": {str(size): mode[size] for size in settings.sizes},
        "success_by_samples": {str(size): curves[size] for size in settings.sizes},
        "demonstrator": {
            "sides_start": {str(k): int((demos.sides[:, 0] == k).sum()) for k in (-1, 0, 1)},
            "sides_goal": {str(k): int((demos.sides[:, 1] == k).sum()) for k in (-1, 0, 1)},
            "demo_weights_success": float(check(demos.queries, weights).mean()),
        },
    }
    report.notes = [
        "Demonstrations from a seeded demonstrator (vmp.datasets.docking), not drawn by a person as the thesis's.",
        f"{settings.n_sets} training sets per size, scored on {settings.n_test} held-out demonstrated "
        f"tasks; GPR, nearest demonstration and straight line sample from N(prediction, {SIGMA} I).",
        f"Author's-code column: its {AUTHOR_SIZE}-demonstration figures with 10 samples; thesis "
        f"column: the thesis's entropy MDN with its mode at {THESIS_SIZE} demonstrations.",
    ]
    report.figure = _figure(world, check, test_q[:8], fitted["MDN NLL+entropy"], curves, mode, seed)
    return report


def _add_rows(
    report: Report, settings: Settings, size: int, name: str, mode: list[float], curves: list[list[float]]
) -> None:
    """The rows of one method at one training size: its mode, then 1, half and all samples."""
    label = f"{name}, {size} demos"
    spread = f"+- {np.std(mode):.3f} over {len(mode)} sets"
    thesis = THESIS_MODE.get(name) if size == THESIS_SIZE else None
    report.add(label, "success rate (mode)", float(np.mean(mode)), thesis, spread)
    mean_curve = np.mean(curves, axis=0)
    for s in sorted({1, (settings.max_samples + 1) // 2, settings.max_samples}):
        author = AUTHOR_TEN.get(name) if size == AUTHOR_SIZE and s == 10 else None
        report.add(label, f"success rate ({s} samples)", float(mean_curve[s - 1]), author=author)


def _figure(
    world: DockingWorld,
    check: DockingCheck,
    queries: np.ndarray,
    model: Generalizer,
    curves: dict[int, dict[str, list[list[float]]]],
    mode: dict[int, dict[str, list[float]]],
    seed: int,
) -> plt.Figure:
    """Success against samples (fig. 4.7 left) and the entropy MDN on example tasks (fig. 4.7 right).

    Solid: the largest training size, dashed: the author's 50 (if run); dotted: the mode there.
    """
    figure = plt.figure(figsize=(15, 6.5))
    grid = figure.add_gridspec(2, 6)
    axis = figure.add_subplot(grid[:, :2])
    largest = max(curves)
    colours = ("tab:orange", "tab:green", "tab:blue", "tab:grey", "black")
    for name, colour in zip((*METHODS, *REFERENCES), colours, strict=True):
        for size, style in ((largest, "o-"), (AUTHOR_SIZE, "--")):
            if size in curves and (size == largest or name in AUTHOR_TEN):
                curve = np.mean(curves[size][name], axis=0)
                label = f"{name}, {size}" if size == largest else None
                axis.plot(np.arange(1, len(curve) + 1), curve, style, color=colour, label=label, lw=1)
        axis.axhline(float(np.mean(mode[largest][name])), color=colour, ls=":", lw=1)
        if name in AUTHOR_TEN:
            axis.plot(10, AUTHOR_TEN[name], "x", color=colour, ms=9)
    axis.plot(
        1, THESIS_MODE["MDN NLL+entropy"], "s", color="tab:green", mfc="none", ms=9, label="thesis, mode"
    )
    axis.set(
        xlabel="samples per query",
        ylabel="success rate",
        ylim=(0, 1),
        title=f"dotted: mode ({largest}); dashed: {AUTHOR_SIZE} demos; x: author's code ({AUTHOR_SIZE})",
    )
    axis.title.set_fontsize(9)
    axis.legend(fontsize=7)
    mixture = model.predict(queries)
    c_s, a_s, c_g, a_g = world.split(queries)
    walls = np.concatenate([world.walls(c_s, a_s), world.walls(c_g, a_g)], axis=1)  # (m, 6, 2, 2)
    for k in range(len(queries)):
        axis = figure.add_subplot(grid[k // 4, 2 + k % 4])
        for wall in walls[k]:
            axis.plot(wall[:, 0], wall[:, 1], color="grey", lw=3)
        component_paths = check.trajectories(
            np.repeat(queries[k : k + 1], mixture.n_components, 0), mixture.means[k]
        )
        for path in component_paths:
            axis.plot(path[:, 0], path[:, 1], "--", lw=0.8)
        attempt = try_samples(model, queries[k], check, 10, rng=seed + k)
        path = check.trajectories(queries[k : k + 1], attempt.weights[None])[0]
        axis.plot(path[:, 0], path[:, 1], "k-" if attempt.success else "r-", lw=1.4)
        axis.set(aspect="equal", title=f"{'success' if attempt.success else 'failed'} after {attempt.tries}")
        axis.title.set_fontsize(8)
        axis.set_xticks([])
        axis.set_yticks([])
    figure.tight_layout()
    return figure
