"""Which form of the failure cost helps, and a shared obstacle branch: ablation on validation tasks.

The random-obstacles task (sec. 4.3.4, 4.4.2) with training sets of 100 demonstrations drawn
from the same pool as ``random-obstacles``, scored on its validation tasks: held-out
demonstrated tasks of the same distribution, disjoint from the pool and from the test tasks the
headline is scored on, so the choices made here do not see the test tasks. The full MDN (K = 3,
entropy weight 50) trained with each form of the failure cost
(:func:`vmp.generalize.mdn_costs.failure_cost`):

- none (NLL + entropy);
- bounded, acting on the mixing coefficients only (our default);
- bounded, acting on the means as well;
- eq. 4.18 as printed (log form, pushing the means), capped at 3 sigma_neg per parameter;
- eq. 4.18 as printed, uncapped;

all with three separate obstacle branch networks (the thesis's), and the default failure cost
with one branch network shared by the three obstacles. Each is scored by the success of its most probable mode and by the share of
tasks one of its K component means solves (the most a perfect choice of the mode could reach);
the nearest demonstration and the straight line (zero weights) calibrate the table.

Measured at a medium size (2 sets of 100 demonstrations, 1000 MDN steps, 200 validation tasks;
one worker, 285 s / 243 s on a shared 2-core machine), seed 0 / seed 1, most probable mode: no
failure cost 0.64 / 0.53, bounded on the mixing only 0.73 / 0.63, bounded on means and mixing
0.65 / 0.55, eq. 4.18 capped 0.07 / 0.05, eq. 4.18 as printed 0.00 / 0.00; three separate
branches 0.73 / 0.68 against the shared branch's 0.73 / 0.63 (measured while the shared branch
was the default): the validation tasks do not favour the shared branch, so the default is now
the thesis's three separate branches; nearest demonstration 0.54 / 0.53, straight line 0.26 /
0.27. Not yet measured at the full size (4 sets, 3000 steps).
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
from app.experiments.random_obstacles import (
    NEAREST,
    STRAIGHT,
    ObstacleTask,
    Settings,
    fit,
    full_mdn,
    prepare,
    training_sets,
)
from app.experiments.report import ProgressCallback, Report
from vmp.generalize.reference import NearestDemonstration, ZeroWeights

DEFAULT = "bounded, mixing only (default)"
SHARED = "bounded, mixing only, one shared obstacle branch"
#: name -> MDN options of the failure cost (None = trained without it); ``shared`` goes to the trunk.
VARIANTS: dict[str, dict[str, Any] | None] = {
    "no failure cost (NLL+entropy)": None,
    DEFAULT: {},
    "bounded, means and mixing": {"failure_moves_means": True},
    "eq. 4.18, capped at 3 sigma": {"failure_form": "log", "failure_moves_means": True},
    "eq. 4.18 as printed": {"failure_form": "log", "failure_moves_means": True, "failure_radius": None},
    SHARED: {"shared": True},
}
#: The thesis's full MDN with 100 demonstrations (sec. 4.4.2), beside its printed cost.
THESIS = {"eq. 4.18 as printed": 0.82}
REFERENCES = {NEAREST: NearestDemonstration, STRAIGHT: ZeroWeights}

FULL = replace(random_obstacles.FULL, sizes=(100,), n_sets=4)
QUICK = replace(random_obstacles.QUICK, sizes=(20,))


@dataclass(frozen=True)
class _Result:
    variant: str
    index: int
    success: float
    solved_by_a_mode: float


def _fit_variant(task: ObstacleTask, job: tuple[str, int, np.ndarray, int]) -> _Result:
    """Train one variant on one training set (variant, index, rows of the pool, seed) and score it."""
    variant, index, rows, model_seed = job
    options = VARIANTS[variant]
    model = full_mdn(task.settings, model_seed, **(options or {}))
    scores = task.score(fit(model, task, rows, options is not None))
    return _Result(variant, index, scores.success, scores.any_mode)


def run(
    seed: int,
    out: Path,
    quick: bool,
    progress: ProgressCallback | None = None,
    settings: Settings | None = None,
) -> Report:
    """Run the ablation on the validation tasks; ``out`` is where the caller writes results.json and plot.png.

    ``settings`` (one training-set size) replaces the sizes ``quick`` selects.
    """
    settings = settings or (QUICK if quick else FULL)
    task, _, _, rng = prepare(settings, seed, "validation")
    (size,) = settings.sizes
    sets = training_sets(settings, rng)
    jobs = [(variant, i, rows, model_seed) for _, i, rows, model_seed in sets for variant in VARIANTS]
    results = map_jobs(_fit_variant, task, jobs, settings.workers, "failure-cost ablation (fits)", progress)
    success = {v: [r.success for r in results if r.variant == v] for v in VARIANTS}
    solved = {v: [r.solved_by_a_mode for r in results if r.variant == v] for v in VARIANTS}
    references = {
        name: [task.score(fit(build(), task, rows, False)).success for _, _, rows, _ in sets]
        for name, build in REFERENCES.items()
    }
    report = Report("failure-ablation", seed, quick)
    metric = "success rate (mode), validation tasks"
    for variant in VARIANTS:
        spread = f"+- {np.std(success[variant]):.3f} over {settings.n_sets} sets of {size} demos"
        report.add(variant, metric, float(np.mean(success[variant])), THESIS.get(variant), spread)
        report.add(variant, "solved by one of the K modes, validation tasks", float(np.mean(solved[variant])))
    for name, values in references.items():
        report.add(name, metric, float(np.mean(values)), None, "calibration: no learned model")
    report.data = {
        "settings": asdict(settings),
        "scored_on": task.split,
        "scored_tasks": task.scored_q.tolist(),
        "training_sets": [rows.tolist() for _, _, rows, _ in sets],
        "success": success,
        "solved_by_one_of_the_modes": solved,
        "references": references,
    }
    report.notes = [
        "Demonstrations from a seeded demonstrator (vmp.datasets.obstacles), not drawn by a person.",
        f"Scored on {settings.n_val} validation tasks, disjoint from the pool and from the "
        f"{settings.n_test} test tasks random-obstacles reports: the choices made here do not see them.",
        f"Three separate obstacle branches (the default) {np.mean(success[DEFAULT]):.2f} against one shared "
        f"branch {np.mean(success[SHARED]):.2f} (most probable mode, the default failure cost).",
        f"The thesis's 0.82 is its full MDN over 30 sets of 100 demonstrations; here {settings.n_sets} sets.",
    ]
    report.figure = _figure(success, solved, references)
    return report


def _figure(
    success: dict[str, list[float]], solved: dict[str, list[float]], references: dict[str, list[float]]
) -> plt.Figure:
    """Mode success and the best-of-K bound per variant, with one dot per training set."""
    figure, axis = plt.subplots(figsize=(10, 4.5))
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
    for (name, rates), style in zip(references.items(), (":", "-."), strict=True):
        axis.axhline(float(np.mean(rates)), color="grey", ls=style, lw=1, label=name)
    axis.set_xticks(x, [v.replace(", ", ",\n", 1) for v in success], fontsize=7)
    axis.set(ylabel="success rate on validation tasks", ylim=(0, 1), title="failure cost on random obstacles")
    axis.legend(fontsize=7, loc="upper right")
    figure.tight_layout()
    return figure
