"""Fig. 4.2: EM against Leave-One-Out EM for a mixture of two MLP experts on two models.

The mapping (4.6) is f(x) = 1/x + 1 for x <= 0 and 1/x - 1 for x > 0: two branches on either
side of a pole, which a mixture of two experts represents with one expert per branch. The
experts are two-layer MLPs of 40 tanh units (as in the thesis), trained full-batch with Adam;
LOO-EM's leave-one-out models are early-stopped (``loo_steps`` against the experts' ``n_steps``,
see :mod:`vmp.generalize.moe`).
Every run starts from a random association of the samples to the experts (the data stay
fixed; a run's seed sets the association and the network initialisations); plain EM and
LOO-EM start from the same association, the expert at query time is that of the nearest
training query.

Data and error are ours: the thesis gives neither its data nor its error measure. Training
data: ``n_train`` evenly spaced x in [-1, 1] (20; none at the pole), w = f(x), no noise. Error
of a run: the mean absolute error |w_hat(x) - f(x)| over 200 evenly spaced test x on each
branch's training interval, [-1, -1/19] and [1/19, 1] for 20 points; the interval between
the innermost samples, where f is unbounded, is left out. A run "finds the association" when
its final assignment separates the branches exactly. ``quick`` runs 3 small runs (16 points,
fewer Adam steps and rounds) for the tests; its leave-one-out models take 150 steps of the
experts' 300, since with 100 only 1 of its 3 runs separates the branches within its 5 rounds
(over seeds 0-19 of this setup: 12 with 100 steps, 14 with 150, 15 with fully trained models).

Calibration rows: the output of the nearest training input, and zero output (zero weights),
scored by the same error; both are fixed by the data, so one value, not one per run.
"""

from __future__ import annotations

import time
from dataclasses import asdict, dataclass
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np
from matplotlib.figure import Figure

from app.experiments.report import ProgressCallback, Report, one_torch_thread, progress_bar
from vmp.generalize.base import Generalizer
from vmp.generalize.moe import MixtureOfExperts
from vmp.generalize.reference import NearestDemonstration, ZeroWeights

THESIS_ERROR = {"em": 2.6, "loo": 0.7}
METHODS = {"em": "EM (4.3-4.4)", "loo": "LOO-EM (4.5)"}
#: Calibration rows: what a learned model must beat.
REFERENCES = {"nearest training input": NearestDemonstration, "zero weights (w = 0)": ZeroWeights}


@dataclass(frozen=True)
class Setup:
    """Sizes of one version of the experiment.

    Attributes:
        n_runs: Random initial associations (the thesis: 30).
        n_train: Evenly spaced training x in [-1, 1] (even, so none is at the pole).
        n_steps: Adam steps of an expert per M-step.
        loo_steps: Adam steps of a leave-one-out model per M-step (early-stopped, see
            :mod:`vmp.generalize.moe`).
        learning_rate: Adam step size.
        n_iterations: Maximum EM rounds.
    """

    n_runs: int = 30
    n_train: int = 20
    n_steps: int = 1000
    loo_steps: int = 100
    learning_rate: float = 0.02
    n_iterations: int = 12


FULL = Setup()
QUICK = Setup(n_runs=3, n_train=16, n_steps=300, loo_steps=150, learning_rate=0.03, n_iterations=5)


def mapping(x: np.ndarray) -> np.ndarray:
    """The two-model mapping of eq. 4.6, elementwise (x != 0)."""
    return np.where(x <= 0, 1.0 / x + 1.0, 1.0 / x - 1.0)


def data(setup: Setup) -> tuple[np.ndarray, np.ndarray]:
    """(n_train,) training x and (400,) test x on the two branches' training intervals."""
    x = np.linspace(-1.0, 1.0, setup.n_train)
    left, right = x[x < 0], x[x > 0]
    test = np.concatenate([np.linspace(left[0], left[-1], 200), np.linspace(right[0], right[-1], 200)])
    return x, test


def train(setup: Setup, em: str, seed: int, x: np.ndarray) -> MixtureOfExperts:
    """Fit one mixture of two MLP experts from a random association."""
    model = MixtureOfExperts(
        n_experts=2,
        expert="mlp",
        em=em,
        selector="nearest",
        init="random",
        n_iterations=setup.n_iterations,
        n_steps=setup.n_steps,
        loo_steps=setup.loo_steps,
        learning_rate=setup.learning_rate,
        seed=seed,
    )
    model.fit(x[:, None], mapping(x)[:, None])
    return model


def error(model: Generalizer, test: np.ndarray) -> float:
    """Mean absolute error of a fitted model's most probable answers (the selected expert's) at the test x."""
    return float(np.mean(np.abs(model.most_probable(test[:, None])[:, 0] - mapping(test))))


def separates(model: MixtureOfExperts, x: np.ndarray) -> bool:
    """Whether the final association puts each branch, whole, in its own expert."""
    left, right = model.labels_[x < 0], model.labels_[x > 0]
    return bool(len(set(left)) == 1 and len(set(right)) == 1 and left[0] != right[0])


def run(seed: int, out: Path, quick: bool, progress: ProgressCallback | None = None) -> Report:
    """Run EM and LOO-EM from the same random associations; report their mean errors."""
    setup = QUICK if quick else FULL
    x, test = data(setup)
    errors: dict[str, list[float]] = {"em": [], "loo": []}
    found: dict[str, list[bool]] = {"em": [], "loo": []}
    rounds: dict[str, list[int]] = {"em": [], "loo": []}
    shown: dict[str, MixtureOfExperts] = {}
    started = time.perf_counter()
    with one_torch_thread(), progress_bar("fig. 4.2: EM vs LOO-EM", 2 * setup.n_runs, progress) as advance:
        for r in range(setup.n_runs):
            for em in ("em", "loo"):
                model = train(setup, em, seed * 1000 + r, x)
                errors[em].append(error(model, test))
                found[em].append(separates(model, x))
                rounds[em].append(model.n_iterations_)
                shown.setdefault(em, model)
                advance()
    report = Report("loo-em", seed, quick)
    for em, label in METHODS.items():
        report.add(
            label, "mean abs error", float(np.mean(errors[em])), THESIS_ERROR[em], f"{setup.n_runs} runs"
        )
        report.add(label, "median abs error", float(np.median(errors[em])))
        report.add(label, "share of runs separating branches", float(np.mean(found[em])))
    references = {
        name: error(make().fit(x[:, None], mapping(x)[:, None]), test) for name, make in REFERENCES.items()
    }
    for name, value in references.items():
        report.add(name, "mean abs error", value, None, "calibration: fixed by the data")
    ratio = float(np.mean(errors["em"]) / np.mean(errors["loo"]))
    report.add("EM / LOO-EM", "error ratio", ratio, THESIS_ERROR["em"] / THESIS_ERROR["loo"])
    report.data = {
        "setup": asdict(setup),
        "errors": errors,
        "separates": found,
        "iterations": rounds,
        "mean_error": {em: float(np.mean(v)) for em, v in errors.items()},
        "reference_error": references,
        "thesis_mean_error": THESIS_ERROR,
        "seconds": time.perf_counter() - started,
    }
    report.notes.append(
        f"Data and error are ours (the thesis gives neither): {setup.n_train} evenly spaced x in [-1, 1], "
        "error = mean |w_hat - f| on each branch's training interval; compare the ratio, not the scale."
    )
    report.figure = figure(x, shown, errors)
    return report


def figure(x: np.ndarray, shown: dict[str, MixtureOfExperts], errors: dict[str, list[float]]) -> Figure:
    """Data, the EM and LOO-EM fits of the first run, and the errors of all runs."""
    fig, axes = plt.subplots(2, 2, figsize=(10, 8))
    grid = np.linspace(-1.0, 1.0, 401)
    branches = [grid[grid < 0], grid[grid > 0]]
    for axis in axes.flat[:3]:
        for branch in branches:
            axis.plot(branch, mapping(branch), "k--", lw=1)
        axis.set_ylim(-25, 25)
        axis.set_xlabel("x (query)")
        axis.set_ylabel("w")
    axes[0, 0].plot(x, mapping(x), "ko", ms=4)
    axes[0, 0].set_title("mapping (4.6) and training data")
    for axis, em in zip((axes[0, 1], axes[1, 0]), ("em", "loo"), strict=True):
        model = shown[em]
        means = model.predict(grid[:, None]).means[:, :, 0]  # (401, K)
        for k, colour in zip(range(model.n_experts), ("tab:blue", "tab:orange"), strict=True):
            axis.plot(grid, means[:, k], color=colour, lw=1, alpha=0.6, label=f"expert {k}")
            mine = model.labels_ == k
            axis.plot(x[mine], mapping(x[mine]), "o", color=colour, ms=5)
        axis.plot(grid, model.most_probable(grid[:, None])[:, 0], "k-", lw=1.5, label="selected expert")
        axis.set_title(f"{METHODS[em]}, run 0: error {errors[em][0]:.3f}")
        axis.legend(loc="lower left", fontsize=8)
    axes[1, 1].boxplot([errors["em"], errors["loo"]], tick_labels=list(METHODS.values()))
    axes[1, 1].set_ylabel("mean abs error per run")
    axes[1, 1].set_title(f"errors over {len(errors['em'])} random initial associations")
    fig.tight_layout()
    return fig
