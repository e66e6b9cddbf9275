"""A success discriminator ranks the MDN's candidates before any trial (thesis sec. 6.2.2, future work).

On random obstacles (sec. 4.4.2) the full MDN's most probable mode fails on tasks where another
of its K modes would have succeeded: choosing the mode, not finding one, is what falls short of
the thesis. Here, per training set of ``random-obstacles`` (the same pool, test tasks and
training sets, so the MDN rows equal that experiment's), the full MDN is fitted, its own
candidates (K means and samples) are checked at ``n_label`` random tasks that nobody
demonstrated (the same kind as the failure buffer's evaluation tasks), and a
:class:`~vmp.generalize.discriminator.SuccessDiscriminator` learns p(success | q, w) from them.
On the test tasks it then picks the top-ranked of the K means, of S samples (S = 1, 5, 10, 30)
and of both; beside them the most probable mode and the best-of-K bound (a perfect choice of
the mode). No candidate is checked on a test task before it is chosen. The same on hit-ball,
where every check is a MuJoCo rollout, is ``discriminator-hit-ball``
(:mod:`app.experiments.discriminator_hit_ball`).
"""

from __future__ import annotations

from dataclasses import asdict, dataclass
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

from app.experiments import random_obstacles
from app.experiments.parallel import map_jobs
from app.experiments.report import ProgressCallback, Report
from vmp.generalize.discriminator import SuccessDiscriminator, checked_candidates

#: Samples the discriminator ranks per test task.
SAMPLE_COUNTS = (1, 5, 10, 30)
MODE = "most probable mode"
RANKED_MODES = "top-ranked of the K modes"
BEST_OF_K = "one of the K modes (bound)"
RANKED_ALL = "top-ranked of the K modes and 30 samples"
#: The thesis's full MDN (sec. 4.4.2), the figure to beat.
THESIS = random_obstacles.THESIS[random_obstacles.FULL_MDN]


def ranked_samples(count: int) -> str:
    return f"top-ranked of {count} sample{'s' * (count > 1)}"


METHODS = (MODE, RANKED_MODES, *(ranked_samples(s) for s in SAMPLE_COUNTS), RANKED_ALL, BEST_OF_K)


@dataclass(frozen=True)
class Settings:
    """Sizes of one run.

    Attributes:
        obstacles: The random-obstacles run whose pool, test tasks and training sets are used.
        n_label: Random tasks whose checked candidates train the discriminator.
        label_samples: Samples per labelled task, besides the K means.
        hidden: The discriminator's hidden layers.
        n_steps: Its training steps.
    """

    obstacles: random_obstacles.Settings = random_obstacles.FULL
    n_label: int = 16000
    label_samples: int = 4
    hidden: tuple[int, ...] = (128, 128)
    n_steps: int = 2000


FULL = Settings()
QUICK = Settings(random_obstacles.QUICK, n_label=60, label_samples=4, hidden=(16,), n_steps=60)


@dataclass(frozen=True)
class _SetResult:
    size: int
    index: int
    success: dict[str, float]  # method -> share of test tasks its chosen weights solve
    label_success: float  # share of the labelled candidates that succeeded


def _score_set(
    shared: tuple[Settings, random_obstacles.ObstacleTask], job: tuple[int, int, np.ndarray, int]
) -> _SetResult:
    """Fit the full MDN on one training set, train the discriminator on its checked candidates, score."""
    settings, task = shared
    size, index, rows, model_seed = job
    mdn = random_obstacles.fit(random_obstacles.full_mdn(settings.obstacles, model_seed), task, rows, True)
    label_rng = np.random.default_rng([model_seed, 1])
    label_q = task.check.world.sample_queries(settings.n_label, label_rng)
    q, found, solved = checked_candidates(
        mdn.predict(label_q), label_q, task.check, settings.label_samples, label_rng
    )
    judge = SuccessDiscriminator(settings.hidden, settings.n_steps, seed=model_seed).fit(q, found, solved)
    mixture = mdn.predict(task.scored_q)
    test_rng = np.random.default_rng([model_seed, 2])
    chosen = {
        RANKED_MODES: judge.choose(mixture, task.scored_q, 0)[0],
        **{
            ranked_samples(s): judge.choose(mixture, task.scored_q, s, test_rng, modes=False)[0]
            for s in SAMPLE_COUNTS
        },
        RANKED_ALL: judge.choose(mixture, task.scored_q, max(SAMPLE_COUNTS), test_rng)[0],
    }
    scores = task.score(
        mdn
    )  # the most probable mode and the best-of-K bound, as random-obstacles scores them
    success = {
        MODE: scores.success,
        **{name: float(task.check(task.scored_q, weights).mean()) for name, weights in chosen.items()},
        BEST_OF_K: scores.any_mode,
    }
    return _SetResult(size, index, success, float(solved.mean()))


def run(
    seed: int,
    out: Path,
    quick: bool,
    progress: ProgressCallback | None = None,
    settings: Settings | None = None,
) -> Report:
    """Run the experiment on random obstacles' test tasks; ``out`` is where the caller writes the results."""
    settings = settings or (QUICK if quick else FULL)
    task, _, _, rng = random_obstacles.prepare(settings.obstacles, seed, "test")
    jobs = random_obstacles.training_sets(settings.obstacles, rng)
    results = map_jobs(
        _score_set,
        (settings, task),
        jobs,
        settings.obstacles.workers,
        "discriminator (training sets)",
        progress,
    )
    sizes = settings.obstacles.sizes
    success = {
        size: {name: [r.success[name] for r in results if r.size == size] for name in METHODS}
        for size in sizes
    }
    report = Report("discriminator", seed, quick)
    for size in sizes:
        for name in METHODS:
            values = np.array(success[size][name])
            thesis = THESIS.get(size) if name == MODE else None
            note = f"+- {values.std():.3f} over {len(values)} sets"
            report.add(f"full MDN, {name}, {size} demos", "success rate", values.mean(), thesis, note)
    report.data = {
        "settings": asdict(settings),
        "success": {str(size): success[size] for size in sizes},
        "labelled_candidates_success": {
            str(size): [r.label_success for r in results if r.size == size] for size in sizes
        },
    }
    report.notes = [
        f"The same pool, test tasks and training sets as random-obstacles seed {seed}; the discriminator "
        f"learns from the full MDN's K means and {settings.label_samples} samples at each of "
        f"{settings.n_label} random tasks, checked like the failure buffer's; no test task is checked before "
        "a candidate is chosen.",
        *(_gain_note(size, success[size]) for size in sizes),
    ]
    report.figure = _figure(success)
    return report


def _gain_note(size: int, success: dict[str, list[float]]) -> str:
    mean = {name: float(np.mean(values)) for name, values in success.items()}
    best = max((name for name in METHODS if name != BEST_OF_K), key=mean.__getitem__)
    thesis = THESIS.get(size)
    versus = "" if thesis is None else f", the thesis's full MDN {thesis:.2f}"
    return (
        f"{size} demos: the most probable mode solves {mean[MODE]:.2f}, the discriminator's pick of the K "
        f"modes {mean[RANKED_MODES]:.2f}, its best ({best}) {mean[best]:.2f}; a perfect choice of the mode "
        f"{mean[BEST_OF_K]:.2f}{versus}."
    )


def _figure(success: dict[int, dict[str, list[float]]]) -> plt.Figure:
    """Success per way of choosing, one panel per training size, the thesis's figure dashed."""
    figure, axes = plt.subplots(1, len(success), figsize=(6.5 * len(success), 4.8), squeeze=False)
    labels = ["mode", "rank K", *(f"rank {s}" for s in SAMPLE_COUNTS), "rank K+30", "best of K"]
    for axis, (size, values) in zip(axes[0], sorted(success.items()), strict=True):
        axis.boxplot([values[name] for name in METHODS], tick_labels=labels)
        if size in THESIS:
            axis.axhline(THESIS[size], color="tab:red", ls="--", lw=1, label="thesis, full MDN (mode)")
            axis.legend(fontsize=8, loc="lower right")
        axis.set(title=f"random obstacles, {size} demonstrations", ylabel="success rate", ylim=(0, 1))
        axis.tick_params(axis="x", labelsize=8, rotation=30)
    figure.tight_layout()
    return figure
