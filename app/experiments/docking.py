"""Docking (thesis sec. 4.4.3, fig. 4.7): success against the number of samples, NLL vs entropy MDN.

A path leaves a U-shaped start station through its opening and enters the goal station through
its opening; start heading, goal position and goal heading are random. Success = both ends
within 1.0 of the station centres and no wall touched. Each model is scored by its most
probable mode and by drawing 1..10 samples per query (success if any succeeds), on held-out
demonstrated tasks, averaged over several training sets. The demonstrations come from the
seeded demonstrator of :mod:`vmp.datasets.docking` (left or right round each station), not from
a person as in the thesis.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import asdict, dataclass
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np
import torch

from app.experiments.report import ProgressCallback, Report, progress_bar
from vmp import VMP
from vmp.datasets.docking import DockingCheck, DockingWorld, make_demos
from vmp.generalize import Generalizer, success_by_samples, try_samples
from vmp.generalize.mdn import MDN
from vmp.generalize.regression import GaussianProcess

METHODS = ("MDN NLL", "MDN NLL+entropy", "GPR")
#: Mode success of the entropy MDN in the thesis (sec. 4.4.3, 100 training demonstrations).
THESIS_MODE = {"MDN NLL+entropy": 0.29}
#: Success with 10 samples in the thesis author's code (50 training demonstrations).
AUTHOR_TEN = {"MDN NLL": 0.57, "MDN NLL+entropy": 0.66, "GPR": 0.16}
#: Reference without learning: zero shape weights, the elementary trajectory's straight line.
STRAIGHT = "straight line (zero weights)"


@dataclass(frozen=True)
class Settings:
    """Sizes of one run.

    Attributes:
        n_train: Demonstrations per training set (the thesis: 100).
        n_test: Held-out demonstrated tasks (the thesis: 100).
        n_sets: Training sets, drawn without replacement from the pool.
        n_pool: Demonstrations the training sets are drawn from.
        max_samples: Largest number of samples per query.
        n_steps: MDN training steps.
        n_kernels: VMP kernels per dimension (the author's default: 30).
    """

    n_train: int = 100
    n_test: int = 100
    n_sets: int = 5
    n_pool: int = 500
    max_samples: int = 10
    n_steps: int = 3000
    n_kernels: int = 30


FULL = Settings()
QUICK = Settings(n_train=30, n_test=20, n_sets=1, n_pool=40, max_samples=3, n_steps=300)


def _models(settings: Settings, seed: int) -> dict[str, Callable[[], Generalizer]]:
    return {
        "MDN NLL": lambda: MDN(entropy_weight=0.0, n_steps=settings.n_steps, seed=seed),
        "MDN NLL+entropy": lambda: MDN(n_steps=settings.n_steps, seed=seed),
        "GPR": GaussianProcess,  # samples from N(mean, 0.01 I), as the thesis's baselines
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
    mode: dict[str, list[float]] = {name: [] for name in METHODS}
    curves: dict[str, list[list[float]]] = {name: [] for name in METHODS}
    fitted: dict[str, Generalizer] = {}
    threads = torch.get_num_threads()
    torch.set_num_threads(1)  # small full-batch networks: one thread is fastest
    try:
        with progress_bar("docking", settings.n_sets * len(METHODS), progress) as advance:
            for i in range(settings.n_sets):
                rows = rng.choice(settings.n_pool, settings.n_train, replace=False)
                for name, build in _models(settings, seed + i).items():
                    model = build().fit(demos.queries[rows], weights[rows])
                    mode[name].append(float(check(test_q, model.most_probable(test_q)).mean()))
                    curve = success_by_samples(model, test_q, check, settings.max_samples, rng)
                    curves[name].append(curve.tolist())
                    fitted[name] = model
                    advance()
    finally:
        torch.set_num_threads(threads)
    straight = float(check(test_q, np.zeros((len(test_q), weights.shape[1]))).mean())
    report = Report("docking", seed, quick)
    for name in METHODS:
        spread = f"+- {np.std(mode[name]):.3f} over {settings.n_sets} sets"
        report.add(name, "success rate (mode)", float(np.mean(mode[name])), THESIS_MODE.get(name), spread)
        mean_curve = np.mean(curves[name], axis=0)
        for s in sorted({1, (settings.max_samples + 1) // 2, settings.max_samples}):
            thesis = AUTHOR_TEN.get(name) if s == 10 else None
            note = "thesis column: author's code, 50 demos" if thesis is not None else ""
            report.add(name, f"success rate ({s} samples)", float(mean_curve[s - 1]), thesis, note)
    report.add(STRAIGHT, "success rate", straight, None, "no learning: what the models must beat")
    report.data = {
        "settings": asdict(settings),
        "straight_line_success": straight,
        "success_mode": mode,
        "success_by_samples": curves,
        "demonstrator": {
            "sides_start": {str(k): int((demos.sides[:, 0] == k).sum()) for k in (-1, 0, 1)},
            "sides_goal": {str(k): int((demos.sides[:, 1] == k).sum()) for k in (-1, 0, 1)},
            "demo_weights_success": float(check(demos.queries, weights).mean()),
        },
    }
    report.notes = [
        "Demonstrations from a seeded demonstrator (vmp.datasets.docking), not drawn by a person as the thesis's.",
        f"{settings.n_train} training demonstrations per set, {settings.n_sets} sets, scored on "
        f"{settings.n_test} held-out demonstrated tasks; GPR samples use Sigma = 0.01 I.",
    ]
    report.figure = _figure(world, check, test_q[:8], fitted["MDN NLL+entropy"], curves, mode, seed)
    return report


def _figure(
    world: DockingWorld,
    check: DockingCheck,
    queries: np.ndarray,
    model: Generalizer,
    curves: dict[str, list[list[float]]],
    mode: dict[str, list[float]],
    seed: int,
) -> plt.Figure:
    """Success against samples (fig. 4.7 left) and the entropy MDN on example tasks (fig. 4.7 right)."""
    figure = plt.figure(figsize=(15, 6.5))
    grid = figure.add_gridspec(2, 6)
    axis = figure.add_subplot(grid[:, :2])
    for name, colour in zip(METHODS, ("tab:orange", "tab:green", "tab:blue"), strict=True):
        curve = np.mean(curves[name], axis=0)
        axis.plot(np.arange(1, len(curve) + 1), curve, "o-", color=colour, label=name)
        axis.axhline(float(np.mean(mode[name])), color=colour, ls=":", lw=1)
        if name in AUTHOR_TEN:
            axis.plot(10, AUTHOR_TEN[name], "x", color=colour, ms=9)
    axis.plot(
        1, THESIS_MODE["MDN NLL+entropy"], "s", color="tab:green", mfc="none", ms=9, label="thesis, mode"
    )
    axis.set(
        xlabel="samples per query",
        ylabel="success rate",
        ylim=(0, 1),
        title="dotted: mode; x: author's code, 10 samples",
    )
    axis.legend(fontsize=8)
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
