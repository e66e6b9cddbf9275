"""Random obstacles (thesis sec. 4.4.2, fig. 4.6): MDN with entropy and failure costs vs GPR/SVR.

Three random discs, a random start and goal; success = the most probable trajectory joins start
and goal without a point inside a disc. Training sets of 100 and 300 demonstrations are drawn
from a pool of demonstrations; every model is scored on the same held-out demonstrated test
tasks. Design choices (the failure cost's form and weight, shared or separate obstacle branches) are made
by ``failure-ablation`` on validation tasks of the same distribution, disjoint from pool and test.
Calibration rows: the nearest training demonstration's weights and zero weights (the straight
line). Sensitivity: every method is also scored against discs of radius 3, the clearance the
demonstrations keep, beside the evaluator's radius 2.
The demonstrations come from the seeded demonstrator of :mod:`vmp.datasets.obstacles` (three
modes: left of, right of, or close to the start-goal line), not from a person as in the thesis.

Measured at a medium size (n_sets = 2, n_steps = 1000, the full pool of 1000, 200 test, 200
validation and 1000 evaluation tasks; one worker, 400 s / 473 s on a shared 2-core machine;
with the shared obstacle branch, the default then),
seed 0 / seed 1, most probable mode on the test tasks, with 100 | 300 demonstrations: full MDN
0.73 / 0.67 | 0.79 / 0.75, with w_neg = 10 0.74 / 0.68 | 0.83 / 0.79, GPR 0.30 / 0.32 | 0.31 /
0.36, SVR 0.43 / 0.41 | 0.41 / 0.44, nearest demonstration 0.54 / 0.58 | 0.58 / 0.62, straight
line 0.28 / 0.31. Against discs of radius 3: full MDN 0.53 / 0.50 | 0.63 / 0.57, GPR 0.15 /
0.14 | 0.16 / 0.17, nearest demonstration 0.35 / 0.38 | 0.37 / 0.40, straight line 0.15 / 0.12.
Not yet measured at the full size (30 sets, 3000 steps, about 40 min).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import asdict, dataclass, replace
from functools import cached_property
from pathlib import Path
from typing import Any, Literal

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

from app.experiments.parallel import map_jobs
from app.experiments.report import ProgressCallback, Report
from vmp import VMP
from vmp.datasets.obstacles import MODES, ObstacleCheck, ObstacleDemos, ObstacleWorld, make_demos
from vmp.generalize.base import Generalizer
from vmp.generalize.mdn import MDN
from vmp.generalize.mdn_network import BranchTrunk
from vmp.generalize.reference import NearestDemonstration, ZeroWeights
from vmp.generalize.regression import GaussianProcess, SupportVectorRegression

FULL_MDN = "MDN NLL+entropy+failure"
#: The full MDN with a ten times heavier failure cost (w_neg = 10; the thesis: 1).
HEAVY_FAILURE = "MDN NLL+entropy+failure, w_neg = 10"
METHODS = ("MDN NLL", "MDN NLL+entropy", FULL_MDN, HEAVY_FAILURE, "GPR", "SVR")
#: The MDNs fitted with the task's success check.
WITH_FAILURES = (FULL_MDN, HEAVY_FAILURE)
#: The thesis's success rates (sec. 4.4.2): full MDN about 82 % / 85 %, GPR and SVR below 30 %.
THESIS: dict[str, dict[int, float]] = {FULL_MDN: {100: 0.82, 300: 0.85}}
_BELOW = 0.30
#: Reference: copy the weights of the nearest training task (standardised query distance).
NEAREST = "nearest demonstration"
#: Reference without learning: zero shape weights, the elementary trajectory's straight line.
STRAIGHT = "straight line (zero weights)"
#: The calibration rows: what a learned model must beat.
REFERENCES = (NEAREST, STRAIGHT)
_NOTES = {"GPR": "thesis: below 30 %", "SVR": "thesis: below 30 %", STRAIGHT: "no learning"}
#: The held-out demonstrated tasks a run can be scored on.
Split = Literal["test", "validation"]


@dataclass(frozen=True)
class Settings:
    """Sizes of one run.

    Attributes:
        sizes: Training-set sizes (demonstrations).
        n_sets: Training sets per size, drawn without replacement from the pool.
        n_pool: Demonstrations the training sets are drawn from.
        n_test: Held-out demonstrated tasks the headline scores every model on.
        n_val: Other held-out demonstrated tasks, for design choices (``failure-ablation``).
        n_eval: Evaluation queries (not demonstrated) that feed the failure buffer.
        n_steps: MDN training steps.
        n_kernels: VMP kernels per dimension.
        workers: Local processes the training sets are spread over (0 = one per CPU; a Ray
            backend spreads them over its cluster instead).
    """

    sizes: tuple[int, ...] = (100, 300)
    n_sets: int = 30
    n_pool: int = 1000
    n_test: int = 200
    n_val: int = 200
    n_eval: int = 1000
    n_steps: int = 3000
    n_kernels: int = 15
    workers: int = 0


#: 30 training sets per size as in the thesis: about 40 min on 2 cores.
FULL = Settings()
QUICK = Settings(sizes=(20, 40), n_sets=1, n_pool=50, n_test=16, n_val=16, n_eval=8, n_steps=40, workers=1)
#: Methods whose K component means are also scored one by one (the best mode selection can do).
MIXTURES = METHODS[:4]


def full_mdn(settings: Settings, seed: int, shared: bool = False, **options: Any) -> MDN:
    """The MDN of sec. 4.4.2: K = 3, one branch per obstacle; ``options`` go to MDN.

    ``shared``: one branch network for all three obstacles instead of the thesis's three
    separate ones; ``failure-ablation`` compares the two on validation tasks, where the shared
    one is no better (see its docstring), so the thesis's is the default.
    """
    trunk = BranchTrunk(n_branches=3, branch_inputs=2, shared=shared)
    return MDN(trunk=trunk, n_steps=settings.n_steps, seed=seed, **options)


def _models(settings: Settings, seed: int) -> dict[str, Callable[[], Generalizer]]:
    return {
        "MDN NLL": lambda: full_mdn(settings, seed, entropy_weight=0.0),
        "MDN NLL+entropy": lambda: full_mdn(settings, seed),
        FULL_MDN: lambda: full_mdn(settings, seed),  # fitted with the success check (see _score_set)
        HEAVY_FAILURE: lambda: full_mdn(settings, seed, failure_weight=10.0),
        "GPR": GaussianProcess,
        "SVR": SupportVectorRegression,
        NEAREST: NearestDemonstration,
        STRAIGHT: ZeroWeights,
    }


@dataclass(frozen=True)
class Scores:
    """How one fitted model does on the scored tasks.

    Attributes:
        success: Share of tasks its most probable weights solve (the evaluator's discs).
        strict_success: The same against discs grown by the demonstrations' clearance.
        any_mode: Share of tasks one of its K component means solves.
        best: (n_scored, D) its most probable weights.
    """

    success: float
    strict_success: float
    any_mode: float
    best: np.ndarray


@dataclass(frozen=True)
class ObstacleTask:
    """The data every training set of a run shares.

    Attributes:
        settings: Sizes of the run.
        split: Which held-out tasks ``scored_q`` are; the other split is not in the task.
        pool_q: (n_pool, 10) queries the training sets are drawn from.
        pool_w: (n_pool, 2 n_kernels) their VMP weights.
        scored_q: (n_test or n_val, 10) held-out demonstrated tasks every model is scored on.
        eval_q: (n_eval, 10) evaluation tasks of the failure buffer.
    """

    settings: Settings
    split: Split
    pool_q: np.ndarray
    pool_w: np.ndarray
    scored_q: np.ndarray
    eval_q: np.ndarray

    @cached_property
    def check(self) -> ObstacleCheck:
        """The task's success check for the run's VMP (built once per process)."""
        return ObstacleCheck(VMP(2, n_kernels=self.settings.n_kernels, elementary="linear"), ObstacleWorld())

    @cached_property
    def strict_check(self) -> ObstacleCheck:
        """The success check with the discs the demonstrations keep clear of (radius + clearance)."""
        world = ObstacleWorld()
        return ObstacleCheck(self.check.vmp, replace(world, radius=world.radius + world.clearance))

    def score(self, model: Generalizer) -> Scores:
        """Success of a fitted model's most probable weights and of its component means."""
        mixture = model.predict(self.scored_q)
        best = mixture.most_probable()
        solved = [self.check(self.scored_q, mixture.means[:, k]) for k in range(mixture.n_components)]
        return Scores(
            float(self.check(self.scored_q, best).mean()),
            float(self.strict_check(self.scored_q, best).mean()),
            float(np.any(solved, axis=0).mean()),
            best,
        )


def prepare(
    settings: Settings, seed: int, split: Split = "test"
) -> tuple[ObstacleTask, ObstacleDemos, np.ndarray, np.random.Generator]:
    """Demonstrations, weights and the task of a run scored on ``split``, and the generator that
    then draws the training sets.

    The seeded generator draws n_pool + n_test + n_val demonstrated tasks (pool, test,
    validation, in this order), then n_eval evaluation tasks: the two splits of a seed are
    disjoint and the same whichever of them a run scores.

    Returns:
        The task, the (n_pool + n_test + n_val) demonstrations, their weights (M, 2 n_kernels)
        and the generator.
    """
    world = ObstacleWorld()
    rng = np.random.default_rng(seed)
    n_pool, n_test = settings.n_pool, settings.n_test
    demos = make_demos(world, n_pool + n_test + settings.n_val, rng)
    eval_queries = world.sample_queries(settings.n_eval, rng)
    vmp = VMP(2, n_kernels=settings.n_kernels, elementary="linear")
    weights = vmp.demo_weights(demos.as_demos())  # (M, 2 N)
    held_out = {"test": slice(n_pool, n_pool + n_test), "validation": slice(n_pool + n_test, None)}
    task = ObstacleTask(
        settings,
        split,
        demos.queries[:n_pool],
        weights[:n_pool],
        demos.queries[held_out[split]],
        eval_queries,
    )
    return task, demos, weights, rng


def training_sets(settings: Settings, rng: np.random.Generator) -> list[tuple[int, int, np.ndarray, int]]:
    """(size, index, rows of the pool, model seed) of ``n_sets`` training sets per size."""
    return [
        (size, i, rng.choice(settings.n_pool, size, replace=False), int(rng.integers(2**31)))
        for size in settings.sizes
        for i in range(settings.n_sets)
    ]


def fit(model: Generalizer, task: ObstacleTask, rows: np.ndarray, with_failures: bool) -> Generalizer:
    """Fit ``model`` on the pool's ``rows``; ``with_failures``: with the success check and evaluation tasks."""
    train_q, train_w = task.pool_q[rows], task.pool_w[rows]
    if with_failures:
        assert isinstance(model, MDN)
        return model.fit(train_q, train_w, success_check=task.check, eval_queries=task.eval_q)
    return model.fit(train_q, train_w)


@dataclass(frozen=True)
class _SetResult:
    size: int
    index: int
    success: dict[str, float]  # method -> success rate of the most probable weights
    strict_success: dict[str, float]  # method -> the same against the demonstrations' discs
    any_mode: dict[str, float]  # mixture method -> share of tasks some component mean solves
    examples: dict[str, np.ndarray]  # method -> (8, n_points, 2) trajectories of the first tasks


def _score_set(task: ObstacleTask, job: tuple[int, int, np.ndarray, int]) -> _SetResult:
    """Fit every method on one training set (size, index, rows of the pool, seed) and score it."""
    size, index, rows, model_seed = job
    success, strict, any_mode, examples = {}, {}, {}, {}
    for name, build in _models(task.settings, model_seed).items():
        scores = task.score(fit(build(), task, rows, name in WITH_FAILURES))
        success[name], strict[name] = scores.success, scores.strict_success
        if name in MIXTURES:
            any_mode[name] = scores.any_mode
        if name in METHODS:
            examples[name] = task.check.trajectories(task.scored_q[:8], scores.best[:8])
    return _SetResult(size, index, success, strict, any_mode, examples)


def run(
    seed: int,
    out: Path,
    quick: bool,
    progress: ProgressCallback | None = None,
    settings: Settings | None = None,
) -> Report:
    """Run the experiment on the test tasks; ``out`` is where the caller writes results.json and plot.png.

    ``settings`` replaces the sizes ``quick`` selects (e.g. another number of workers).
    """
    settings = settings or (QUICK if quick else FULL)
    task, demos, weights, rng = prepare(settings, seed, "test")
    jobs = training_sets(settings, rng)
    results = map_jobs(_score_set, task, jobs, settings.workers, "random obstacles (training sets)", progress)
    names = (*METHODS, *REFERENCES)

    def per_size(field: str, methods: tuple[str, ...]) -> dict[int, dict[str, list[float]]]:
        return {
            size: {name: [getattr(r, field)[name] for r in results if r.size == size] for name in methods}
            for size in settings.sizes
        }

    success, strict = per_size("success", names), per_size("strict_success", names)
    any_mode = per_size("any_mode", MIXTURES)
    world = ObstacleWorld()
    strict_radius = task.strict_check.world.radius
    report = Report("random-obstacles", seed, quick)
    for size in settings.sizes:
        for name in names:
            values = np.array(success[size][name])
            thesis = _BELOW if name in ("GPR", "SVR") else THESIS.get(name, {}).get(size)
            spread = f"+- {values.std():.3f} over {len(values)} sets"
            report.add(
                f"{name}, {size} demos",
                "success rate (mode)",
                values.mean(),
                thesis,
                f"{spread}; {_NOTES.get(name, '')}".strip("; "),
            )
        for name in MIXTURES:
            report.add(
                f"{name}, {size} demos",
                "solved by one of the K modes",
                float(np.mean(any_mode[size][name])),
                None,
                "the most a perfect choice of the mode could reach",
            )
        for name in names:
            report.add(
                f"{name}, {size} demos",
                f"success rate (mode), discs of radius {strict_radius:g}",
                float(np.mean(strict[size][name])),
                None,
                f"sensitivity: the clearance the demonstrations keep (evaluator: radius {world.radius:g})",
            )
    report.data = {
        "settings": asdict(settings),
        "scored_on": task.split,
        "straight_line_success": float(np.mean([r.success[STRAIGHT] for r in results])),
        "success": {str(size): success[size] for size in settings.sizes},
        "strict_radius": strict_radius,
        "success_strict_radius": {str(size): strict[size] for size in settings.sizes},
        "solved_by_one_of_the_modes": {str(size): any_mode[size] for size in settings.sizes},
        "training_sets": {
            str(size): [rows.tolist() for s, _, rows, _ in jobs if s == size] for size in settings.sizes
        },
        "demonstrator": {
            "modes": {MODES[k]: int((demos.modes == k - 1).sum()) for k in range(3)},
            "tasks_with_several_modes": float((demos.feasible.sum(axis=1) > 1).mean()),
            "demo_weights_success": float(task.check(demos.queries, weights).mean()),
            "demo_weights_success_strict_radius": float(task.strict_check(demos.queries, weights).mean()),
        },
    }
    report.notes = [
        "Demonstrations from a seeded demonstrator (vmp.datasets.obstacles), not drawn by a person as the thesis's.",
        f"Scored on {settings.n_test} held-out demonstrated test tasks; the design choices (failure cost, "
        f"separate obstacle branches) were made by failure-ablation on {settings.n_val} other validation tasks. "
        f"The failure buffer is fed by {settings.n_eval} other random tasks, checked every 100 steps.",
        *_calibration_notes(success),
        *_gap_notes(success, any_mode),
    ]
    last = max(results, key=lambda r: (r.size, r.index))
    report.figure = _figure(world, task.scored_q[:8], last.examples, success)
    return report


def _calibration_notes(success: dict[int, dict[str, list[float]]]) -> list[str]:
    """What the straight line and the nearest demonstration already solve, per training size."""
    return [
        f"{size} demos: the straight line solves {np.mean(success[size][STRAIGHT]):.2f} of the test tasks "
        f"and the nearest demonstration {np.mean(success[size][NEAREST]):.2f}; GPR {np.mean(success[size]['GPR']):.2f}, "
        f"SVR {np.mean(success[size]['SVR']):.2f} (the thesis: below {_BELOW:.2f})."
        for size in success
    ]


def _gap_notes(
    success: dict[int, dict[str, list[float]]], any_mode: dict[int, dict[str, list[float]]]
) -> list[str]:
    """What the failure cost adds, by how much the full MDN misses the thesis, and why we think so."""
    notes = []
    for size in success:
        full, heavy, entropy = (
            float(np.mean(success[size][name])) for name in (FULL_MDN, HEAVY_FAILURE, "MDN NLL+entropy")
        )
        reachable = float(np.mean(any_mode[size][FULL_MDN]))
        line = (
            f"{size} demos: the failure cost takes the most probable mode from {entropy:.2f} (NLL+entropy) "
            f"to {full:.2f} (w_neg = 1, the thesis's) and {heavy:.2f} (w_neg = 10); one of the full MDN's "
            f"K modes solves {reachable:.2f} of the tasks."
        )
        thesis = THESIS[FULL_MDN].get(size)
        if thesis is not None and full < thesis:
            line += f" That is {thesis - full:.2f} below the thesis's {thesis:.2f}."
        notes.append(line)
    if any(float(np.mean(success[size][FULL_MDN])) < THESIS[FULL_MDN].get(size, 0.0) for size in success):
        notes.append(
            "Why we think we fall short: the failure buffer teaches the mixing coefficients which mode to "
            "pick only at the evaluation tasks, and the gap to the 'one of the K modes' rows is that choice "
            "generalising imperfectly to new tasks; and our demonstrator picks a feasible mode at random "
            "per task and keeps the widest berth, so its paths depend on the obstacles more sharply than a "
            "person's three stereotyped shapes (fig. 4.6 right; see the nearest-demonstration row)."
        )
    return notes


_SHORT = {
    "MDN NLL": "NLL",
    "MDN NLL+entropy": "+entropy",
    FULL_MDN: "+failure",
    HEAVY_FAILURE: "+failure x10",
    "GPR": "GPR",
    "SVR": "SVR",
    NEAREST: "nearest",
    STRAIGHT: "line",
}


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
        zip(
            METHODS,
            ("tab:orange", "tab:green", "tab:red", "tab:brown", "tab:blue", "tab:purple"),
            strict=True,
        )
    )
    for row, size in enumerate(sorted(success)):
        axis = figure.add_subplot(grid[row, :2])
        axis.boxplot([success[size][name] for name in _SHORT], tick_labels=list(_SHORT.values()))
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
