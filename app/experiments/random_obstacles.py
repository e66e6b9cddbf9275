"""Random obstacles (thesis sec. 4.4.2, fig. 4.6): MDN with entropy and failure costs vs GPR/SVR.

Three random discs, a random start and goal; success = the most probable trajectory joins start
and goal without a point inside a disc. Training sets of 100 and 300 demonstrations are drawn
from a pool of demonstrations; every model is scored on the same held-out demonstrated tasks.
The demonstrations come from the seeded demonstrator of :mod:`vmp.datasets.obstacles` (three
modes: left of, right of, or close to the start-goal line), not from a person as in the thesis.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import asdict, dataclass
from functools import partial
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np
import torch

from app.experiments.report import Report, progress
from vmp import VMP
from vmp.datasets.obstacles import MODES, ObstacleCheck, ObstacleWorld, make_demos
from vmp.generalize.base import Generalizer
from vmp.generalize.mdn import MDN
from vmp.generalize.mdn_network import BranchTrunk
from vmp.generalize.regression import GaussianProcess, SupportVectorRegression

FULL_MDN = "MDN NLL+entropy+failure"
METHODS = ("MDN NLL", "MDN NLL+entropy", FULL_MDN, "GPR", "SVR")
#: The thesis's success rates (sec. 4.4.2): full MDN about 82 % / 85 %, GPR and SVR below 30 %.
THESIS: dict[str, dict[int, float]] = {FULL_MDN: {100: 0.82, 300: 0.85}}
_BELOW = 0.30
#: Reference: copy the weights of the nearest training task (standardised query distance).
NEAREST = "nearest demonstration"


@dataclass(frozen=True)
class Settings:
    """Sizes of one run.

    Attributes:
        sizes: Training-set sizes (demonstrations).
        n_sets: Training sets per size, drawn without replacement from the pool.
        n_pool: Demonstrations the training sets are drawn from.
        n_test: Held-out demonstrated tasks every model is scored on.
        n_eval: Evaluation queries (not demonstrated) that feed the failure buffer.
        n_steps: MDN training steps.
        n_kernels: VMP kernels per dimension.
    """

    sizes: tuple[int, ...] = (100, 300)
    n_sets: int = 30
    n_pool: int = 1000
    n_test: int = 200
    n_eval: int = 200
    n_steps: int = 3000
    n_kernels: int = 15


#: 30 training sets per size as in the thesis: about 40 min on 2 cores.
FULL = Settings()
QUICK = Settings(sizes=(20, 40), n_sets=1, n_pool=50, n_test=16, n_eval=8, n_steps=40)


def _models(settings: Settings, seed: int) -> dict[str, Callable[[], Generalizer]]:
    # one branch per obstacle (sec. 4.4.2), one network for all three: the obstacles are
    # interchangeable (test success 0.67 against 0.57 with three separate branches, 100 demos)
    trunk = BranchTrunk(n_branches=3, branch_inputs=2, shared=True)
    mdn = partial(MDN, trunk=trunk, n_steps=settings.n_steps, seed=seed, failure_every=100)
    return {
        "MDN NLL": lambda: mdn(entropy_weight=0.0),
        "MDN NLL+entropy": mdn,
        FULL_MDN: mdn,  # fitted with the success check (see run)
        "GPR": GaussianProcess,
        "SVR": SupportVectorRegression,
    }


def run(seed: int, out: Path, quick: bool) -> Report:
    """Run the experiment; ``out`` is where the caller writes results.json and plot.png."""
    settings = QUICK if quick else FULL
    world = ObstacleWorld()
    rng = np.random.default_rng(seed)
    demos = make_demos(world, settings.n_pool + settings.n_test, rng)
    eval_queries = world.sample_queries(settings.n_eval, rng)
    vmp = VMP(2, n_kernels=settings.n_kernels, elementary="linear")
    weights = vmp.demo_weights(demos.as_demos())  # (M, 2 N)
    check = ObstacleCheck(vmp, world)
    test_q = demos.queries[settings.n_pool :]
    pool_q, pool_w = demos.queries[: settings.n_pool], weights[: settings.n_pool]
    success: dict[int, dict[str, list[float]]] = {
        size: {name: [] for name in (*METHODS, NEAREST)} for size in settings.sizes
    }
    examples: dict[str, np.ndarray] = {}
    threads = torch.get_num_threads()
    torch.set_num_threads(1)  # small full-batch networks: one thread is fastest
    try:
        total = len(settings.sizes) * settings.n_sets * len(METHODS)
        with progress("random obstacles", total) as advance:
            for size in settings.sizes:
                for i in range(settings.n_sets):
                    rows = rng.choice(settings.n_pool, size, replace=False)
                    copied = _nearest(pool_q[rows], pool_w[rows], test_q)
                    success[size][NEAREST].append(float(check(test_q, copied).mean()))
                    for name, build in _models(settings, seed + i).items():
                        model = build()
                        if name == FULL_MDN:
                            assert isinstance(model, MDN)
                            model.fit(
                                pool_q[rows], pool_w[rows], success_check=check, eval_queries=eval_queries
                            )
                        else:
                            model.fit(pool_q[rows], pool_w[rows])
                        best = model.most_probable(test_q)
                        success[size][name].append(float(check(test_q, best).mean()))
                        examples[name] = check.trajectories(test_q[:8], best[:8])
                        advance()
    finally:
        torch.set_num_threads(threads)
    report = Report("random-obstacles", seed, quick)
    for size in settings.sizes:
        for name in (*METHODS, NEAREST):
            values = np.array(success[size][name])
            thesis = _BELOW if name in ("GPR", "SVR") else THESIS.get(name, {}).get(size)
            note = "thesis: below 30 %" if name in ("GPR", "SVR") else ""
            spread = f"+- {values.std():.3f} over {len(values)} sets"
            report.add(
                f"{name}, {size} demos",
                "success rate (mode)",
                values.mean(),
                thesis,
                f"{spread}; {note}".strip("; "),
            )
    report.data = {
        "settings": asdict(settings),
        "success": {str(size): success[size] for size in settings.sizes},
        "demonstrator": {
            "modes": {MODES[k]: int((demos.modes == k - 1).sum()) for k in range(3)},
            "tasks_with_several_modes": float((demos.feasible.sum(axis=1) > 1).mean()),
            "demo_weights_success": float(check(demos.queries, weights).mean()),
        },
    }
    report.notes = [
        "Demonstrations from a seeded demonstrator (vmp.datasets.obstacles), not drawn by a person as the thesis's.",
        f"Scored on {settings.n_test} held-out demonstrated tasks; the failure buffer is fed by "
        f"{settings.n_eval} other random tasks, checked every 100 steps.",
        *_gap_notes(success),
    ]
    report.figure = _figure(world, test_q[:8], examples, success)
    return report


def _nearest(train_q: np.ndarray, train_w: np.ndarray, queries: np.ndarray) -> np.ndarray:
    """(m, D) weights of the nearest of the (n, n_inputs) training queries, in standardised units."""
    mean, scale = train_q.mean(axis=0), train_q.std(axis=0)
    distance = ((((queries - mean) / scale)[:, None] - ((train_q - mean) / scale)[None]) ** 2).sum(axis=2)
    return np.asarray(train_w[distance.argmin(axis=1)])


def _gap_notes(success: dict[int, dict[str, list[float]]]) -> list[str]:
    """By how much the full MDN misses the thesis's figures, and why we think so."""
    notes = []
    for size, thesis in THESIS[FULL_MDN].items():
        if size in success and (ours := float(np.mean(success[size][FULL_MDN]))) < thesis:
            best = max(METHODS[:3], key=lambda name: np.mean(success[size][name]))
            notes.append(
                f"{size} demos: the full MDN reaches {ours:.2f}, {thesis - ours:.2f} below the thesis's "
                f"{thesis:.2f} (best MDN here: {best}, {np.mean(success[size][best]):.2f})."
            )
    if notes:
        notes.append(
            "Why we think so: (1) the failure cost (eq. 4.18, sigma_neg = the smallest weight variance, "
            "capped at 3 sigma) does not raise the success here, and with a larger sigma_neg it pushes the "
            "means off the demonstrations (0.30 and 0.04 with 5 % and 20 % of the mean weight variance, "
            "one set of 100 demos); (2) our demonstrator picks a feasible mode at random per task and aims "
            "for the widest berth, so its paths depend on the obstacles more sharply than a person's three "
            "stereotyped shapes (fig. 4.6 right): see the nearest-demonstration row, and about half the "
            "MDN's failures choose a mode the task does not admit, half miss narrowly in an admitted one."
        )
    return notes


def _figure(
    world: ObstacleWorld,
    queries: np.ndarray,
    examples: dict[str, np.ndarray],
    success: dict[int, dict[str, list[float]]],
) -> plt.Figure:
    """Success rates per method and size (fig. 4.6 left) and example tasks (fig. 4.6 right)."""
    figure = plt.figure(figsize=(15, 6.5))
    grid = figure.add_gridspec(2, 6)
    colours = dict(
        zip(METHODS, ("tab:orange", "tab:green", "tab:red", "tab:blue", "tab:purple"), strict=True)
    )
    for row, size in enumerate(sorted(success)):
        axis = figure.add_subplot(grid[row, :2])
        axis.boxplot(
            [success[size][name] for name in METHODS], tick_labels=[m.replace("MDN ", "") for m in METHODS]
        )
        if size in THESIS[FULL_MDN]:
            axis.axhline(THESIS[FULL_MDN][size], color="tab:red", ls="--", lw=1, label="thesis, full MDN")
        axis.axhline(_BELOW, color="grey", ls=":", lw=1, label="thesis, GPR/SVR below")
        axis.set(title=f"{size} demonstrations", ylabel="success rate", ylim=(0, 1))
        axis.tick_params(axis="x", labelsize=7)
        axis.legend(fontsize=7, loc="lower right")
    centres, starts, goals = world.split(queries)
    for k in range(len(queries)):
        axis = figure.add_subplot(grid[k // 4, 2 + k % 4])
        for centre in centres[k]:
            axis.add_patch(plt.Circle(tuple(centre), world.radius, color="grey", alpha=0.5))
        for name, paths in examples.items():
            axis.plot(paths[k, :, 0], paths[k, :, 1], color=colours[name], lw=1.2, label=name)
        axis.plot(*starts[k], "ko", ms=4)
        axis.plot(*goals[k], "k*", ms=7)
        axis.set(
            xlim=(-world.workspace, world.workspace), ylim=(-world.workspace, world.workspace), aspect="equal"
        )
        axis.set_xticks([])
        axis.set_yticks([])
    figure.axes[-1].legend(fontsize=6, loc="lower right")
    figure.tight_layout()
    return figure
