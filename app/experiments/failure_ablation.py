"""Which form of the failure cost helps: ablation on the random-obstacles task (sec. 4.3.4, 4.4.2).

The same training sets of 100 demonstrations, evaluation tasks and held-out tests as
``random-obstacles``; the full MDN (K = 3, shared obstacle branch, entropy weight 50) trained
with each form of the failure cost (:func:`vmp.generalize.mdn_costs.failure_cost`):

- none (NLL + entropy);
- bounded, acting on the mixing coefficients only (our default);
- bounded, acting on the means as well;
- eq. 4.18 as printed (log form, pushing the means), capped at 3 sigma_neg per parameter;
- eq. 4.18 as printed, uncapped.

Each is scored by the success of its most probable mode and by the share of tasks one of its
K component means solves (the most a perfect choice of the mode could reach).
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, replace
from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

from app.experiments import random_obstacles
from app.experiments.parallel import map_jobs
from app.experiments.random_obstacles import ObstacleTask, full_mdn, prepare
from app.experiments.report import ProgressCallback, Report

#: name -> MDN options of the failure cost (None = trained without it).
VARIANTS: dict[str, dict[str, Any] | None] = {
    "no failure cost (NLL+entropy)": None,
    "bounded, mixing only (default)": {},
    "bounded, means and mixing": {"failure_moves_means": True},
    "eq. 4.18, capped at 3 sigma": {"failure_form": "log", "failure_moves_means": True},
    "eq. 4.18 as printed": {"failure_form": "log", "failure_moves_means": True, "failure_radius": None},
}
#: The thesis's full MDN with 100 demonstrations (sec. 4.4.2), beside its printed cost.
THESIS = {"eq. 4.18 as printed": 0.82}

FULL = replace(random_obstacles.FULL, sizes=(100,), n_sets=4)
QUICK = replace(random_obstacles.QUICK, sizes=(20,))


@dataclass(frozen=True)
class _Result:
    variant: str
    index: int
    success: float
    solved_by_a_mode: float


def _fit_variant(task: ObstacleTask, job: tuple[str, int, np.ndarray]) -> _Result:
    """Train one variant on one training set (variant, index, rows of the pool) and score it."""
    variant, index, rows = job
    options = VARIANTS[variant]
    model = full_mdn(task.settings, task.seed + index, **(options or {}))
    train_q, train_w = task.pool_q[rows], task.pool_w[rows]
    if options is None:
        model.fit(train_q, train_w)
    else:
        model.fit(train_q, train_w, success_check=task.check, eval_queries=task.eval_q)
    success, solved, _ = task.score(model)
    return _Result(variant, index, success, solved)


def run(seed: int, out: Path, quick: bool, progress: ProgressCallback | None = None) -> Report:
    """Run the ablation; ``out`` is where the caller writes results.json and plot.png."""
    settings = QUICK if quick else FULL
    task, _, _, rng = prepare(settings, seed)
    (size,) = settings.sizes
    sets = [rng.choice(settings.n_pool, size, replace=False) for _ in range(settings.n_sets)]
    jobs = [(variant, i, rows) for i, rows in enumerate(sets) for variant in VARIANTS]
    results = map_jobs(_fit_variant, task, jobs, settings.workers, "failure-cost ablation (fits)", progress)
    success = {v: [r.success for r in results if r.variant == v] for v in VARIANTS}
    solved = {v: [r.solved_by_a_mode for r in results if r.variant == v] for v in VARIANTS}
    report = Report("failure-ablation", seed, quick)
    for variant in VARIANTS:
        spread = f"+- {np.std(success[variant]):.3f} over {settings.n_sets} sets of {size} demos"
        report.add(
            variant, "success rate (mode)", float(np.mean(success[variant])), THESIS.get(variant), spread
        )
        report.add(variant, "solved by one of the K modes", float(np.mean(solved[variant])))
    report.data = {"settings": asdict(settings), "success": success, "solved_by_one_of_the_modes": solved}
    report.notes = [
        "Demonstrations from a seeded demonstrator (vmp.datasets.obstacles), not drawn by a person.",
        f"The thesis's 0.82 is its full MDN over 30 sets of 100 demonstrations; here {settings.n_sets} sets.",
    ]
    report.figure = _figure(success, solved)
    return report


def _figure(success: dict[str, list[float]], solved: dict[str, list[float]]) -> plt.Figure:
    """Mode success and the best-of-K bound per variant, with one dot per training set."""
    figure, axis = plt.subplots(figsize=(9, 4.5))
    x = np.arange(len(success))
    for offset, values, label in (
        (-0.18, success, "most probable mode"),
        (0.18, solved, "one of the K modes"),
    ):
        means = [np.mean(values[v]) for v in success]
        axis.bar(x + offset, means, width=0.34, label=label, alpha=0.8)
        for i, v in enumerate(success):
            axis.plot(np.full(len(values[v]), x[i] + offset), values[v], "k.", ms=4)
    axis.axhline(0.82, color="tab:red", ls="--", lw=1, label="thesis, full MDN (100 demos)")
    axis.set_xticks(x, [v.replace(", ", ",\n", 1) for v in success], fontsize=8)
    axis.set(ylabel="success rate on held-out tasks", ylim=(0, 1), title="failure cost on random obstacles")
    axis.legend(fontsize=8, loc="upper right")
    figure.tight_layout()
    return figure
