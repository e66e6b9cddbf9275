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
from functools import cached_property
from pathlib import Path
from typing import Any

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
        workers: Processes the training sets are spread over (0 = one per CPU).
    """

    sizes: tuple[int, ...] = (100, 300)
    n_sets: int = 30
    n_pool: int = 1000
    n_test: int = 200
    n_eval: int = 1000
    n_steps: int = 3000
    n_kernels: int = 15
    workers: int = 0


#: 30 training sets per size as in the thesis: about 40 min on 2 cores.
FULL = Settings()
QUICK = Settings(sizes=(20, 40), n_sets=1, n_pool=50, n_test=16, n_eval=8, n_steps=40, workers=1)
#: Methods whose K component means are also scored one by one (the best mode selection can do).
MIXTURES = METHODS[:4]


def full_mdn(settings: Settings, seed: int, **options: Any) -> MDN:
    """The MDN of sec. 4.4.2: K = 3, one shared branch per obstacle; ``options`` go to MDN."""
    # one network for all three obstacles: they are interchangeable (test success 0.67 against
    # 0.57 with three separate branches, 100 demos)
    trunk = BranchTrunk(n_branches=3, branch_inputs=2, shared=True)
    return MDN(trunk=trunk, n_steps=settings.n_steps, seed=seed, **options)


def _models(settings: Settings, seed: int) -> dict[str, Callable[[], Generalizer]]:
    return {
        "MDN NLL": lambda: full_mdn(settings, seed, entropy_weight=0.0),
        "MDN NLL+entropy": lambda: full_mdn(settings, seed),
        FULL_MDN: lambda: full_mdn(settings, seed),  # fitted with the success check (see _score_set)
        HEAVY_FAILURE: lambda: full_mdn(settings, seed, failure_weight=10.0),
        "GPR": GaussianProcess,
        "SVR": SupportVectorRegression,
    }


@dataclass(frozen=True)
class ObstacleTask:
    """The data every training set of a run shares.

    Attributes:
        settings: Sizes of the run.
        seed: The run's seed (models are seeded with seed + the set's index).
        pool_q: (n_pool, 10) queries the training sets are drawn from.
        pool_w: (n_pool, 2 n_kernels) their VMP weights.
        test_q: (n_test, 10) held-out demonstrated tasks.
        eval_q: (n_eval, 10) evaluation tasks of the failure buffer.
    """

    settings: Settings
    seed: int
    pool_q: np.ndarray
    pool_w: np.ndarray
    test_q: np.ndarray
    eval_q: np.ndarray

    @cached_property
    def check(self) -> ObstacleCheck:
        """The task's success check for the run's VMP (built once per process)."""
        return ObstacleCheck(VMP(2, n_kernels=self.settings.n_kernels, elementary="linear"), ObstacleWorld())

    def score(self, model: Generalizer) -> tuple[float, float, np.ndarray]:
        """Success of the most probable weights on the test tasks, the share some component mean
        solves, and the most probable weights (n_test, D)."""
        check = self.check
        mixture = model.predict(self.test_q)
        best = mixture.most_probable()
        solved = [check(self.test_q, mixture.means[:, k]) for k in range(mixture.n_components)]
        return float(check(self.test_q, best).mean()), float(np.any(solved, axis=0).mean()), best


def prepare(
    settings: Settings, seed: int
) -> tuple[ObstacleTask, ObstacleDemos, np.ndarray, np.random.Generator]:
    """Demonstrations, weights and tasks of a run, and the generator that then draws the sets."""
    world = ObstacleWorld()
    rng = np.random.default_rng(seed)
    demos = make_demos(world, settings.n_pool + settings.n_test, rng)
    eval_queries = world.sample_queries(settings.n_eval, rng)
    vmp = VMP(2, n_kernels=settings.n_kernels, elementary="linear")
    weights = vmp.demo_weights(demos.as_demos())  # (M, 2 N)
    task = ObstacleTask(
        settings,
        seed,
        demos.queries[: settings.n_pool],
        weights[: settings.n_pool],
        demos.queries[settings.n_pool :],
        eval_queries,
    )
    return task, demos, weights, rng


@dataclass(frozen=True)
class _SetResult:
    size: int
    index: int
    success: dict[str, float]  # method -> success rate of the most probable weights
    any_mode: dict[str, float]  # mixture method -> share of tasks some component mean solves
    examples: dict[str, np.ndarray]  # method -> (8, n_points, 2) trajectories of the first tasks


def _score_set(task: ObstacleTask, job: tuple[int, int, np.ndarray]) -> _SetResult:
    """Fit every method on one training set (size, index, rows of the pool) and score it."""
    size, index, rows = job
    check = task.check
    train_q, train_w = task.pool_q[rows], task.pool_w[rows]
    success = {NEAREST: float(check(task.test_q, _nearest(train_q, train_w, task.test_q)).mean())}
    any_mode, examples = {}, {}
    for name, build in _models(task.settings, task.seed + index).items():
        model = build()
        if name in WITH_FAILURES:
            assert isinstance(model, MDN)
            model.fit(train_q, train_w, success_check=check, eval_queries=task.eval_q)
        else:
            model.fit(train_q, train_w)
        success[name], solved, best = task.score(model)
        if name in MIXTURES:
            any_mode[name] = solved
        examples[name] = check.trajectories(task.test_q[:8], best[:8])
    return _SetResult(size, index, success, any_mode, examples)


def run(
    seed: int,
    out: Path,
    quick: bool,
    progress: ProgressCallback | None = None,
    settings: Settings | None = None,
) -> Report:
    """Run the experiment; ``out`` is where the caller writes results.json and plot.png.

    ``settings`` replaces the sizes ``quick`` selects (e.g. another number of workers).
    """
    settings = settings or (QUICK if quick else FULL)
    task, demos, weights, rng = prepare(settings, seed)
    check = task.check
    world = ObstacleWorld()
    jobs = [
        (size, i, rng.choice(settings.n_pool, size, replace=False))
        for size in settings.sizes
        for i in range(settings.n_sets)
    ]
    results = map_jobs(_score_set, task, jobs, settings.workers, "random obstacles (training sets)", progress)
    success = {
        size: {name: [r.success[name] for r in results if r.size == size] for name in (*METHODS, NEAREST)}
        for size in settings.sizes
    }
    any_mode = {
        size: {name: [r.any_mode[name] for r in results if r.size == size] for name in MIXTURES}
        for size in settings.sizes
    }
    straight = float(check(task.test_q, np.zeros((len(task.test_q), weights.shape[1]))).mean())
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
        for name in MIXTURES:
            report.add(
                f"{name}, {size} demos",
                "solved by one of the K modes",
                float(np.mean(any_mode[size][name])),
                None,
                "the most a perfect choice of the mode could reach",
            )
    report.add(STRAIGHT, "success rate", straight, None, "no learning: what the models must beat")
    report.data = {
        "settings": asdict(settings),
        "straight_line_success": straight,
        "success": {str(size): success[size] for size in settings.sizes},
        "solved_by_one_of_the_modes": {str(size): any_mode[size] for size in settings.sizes},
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
        *_gap_notes(success, any_mode),
    ]
    last = max(results, key=lambda r: (r.size, r.index))
    report.figure = _figure(world, task.test_q[:8], last.examples, success)
    return report


def _nearest(train_q: np.ndarray, train_w: np.ndarray, queries: np.ndarray) -> np.ndarray:
    """(m, D) weights of the nearest of the (n, n_inputs) training queries, in standardised units."""
    mean, scale = train_q.mean(axis=0), train_q.std(axis=0)
    distance = ((((queries - mean) / scale)[:, None] - ((train_q - mean) / scale)[None]) ** 2).sum(axis=2)
    return np.asarray(train_w[distance.argmin(axis=1)])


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
        axis.boxplot([success[size][name] for name in METHODS], tick_labels=[_SHORT[m] for m in METHODS])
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
