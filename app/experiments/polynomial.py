"""Fig. 4.5: from the coefficients of a 5th-order polynomial to the VMP weights of its trajectory.

Task (thesis sec. 4.4.1 and 2.2.1): y(s) = sum_{k=1..5} a_k s^k on s = t / T in [0, 1], with the
coefficients a_k drawn i.i.d. from U(-1, 1) by a seeded generator. The query is q = (a_1, ..., a_5);
the demonstration is the polynomial sampled at 100 points, encoded as a 1-D VMP with 20 kernels and
the linear elementary trajectory (its weights, eq. 4.10, are the training targets). Each run draws
30 training and 20 test polynomials; every method learns q -> w on the training pairs.

Error: for each test polynomial the RMSE between the true polynomial and the trajectory of the
predicted weights (most probable weights for the MDNs), generated through the polynomial's true
start y(0) = 0 and goal y(1) = sum_k a_k, over the 100 points; averaged over the 20 test
polynomials of a run. The table gives its mean over the runs.

Calibration rows: the weights of the training polynomial with the nearest coefficients
(standardised units) and zero weights (the straight line from y(0) to y(1)), scored alike.

The mapping q -> w is exactly linear here (w is a linear function of the trajectory, which is linear
in a), which is why a GP with the dot-product kernel reproduces it almost perfectly (appendix A).
"""

from __future__ import annotations

import time
import warnings
from collections.abc import Callable
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np
from sklearn.exceptions import ConvergenceWarning

from app.experiments.report import ProgressCallback, Report, one_torch_thread, progress_bar
from vmp import VMP
from vmp.generalize.base import Generalizer
from vmp.generalize.mdn import MDN
from vmp.generalize.reference import NearestDemonstration, ZeroWeights
from vmp.generalize.regression import (
    GaussianProcess,
    KernelRegression,
    LocallyWeightedRegression,
    SupportVectorRegression,
)

N_TRAIN, N_TEST = 30, 20
N_POINTS, N_KERNELS, ORDER = 100, 20, 5
FULL_RUNS, QUICK_RUNS = 60, 2
FULL_STEPS, QUICK_STEPS = 2000, 300

S = np.linspace(0.0, 1.0, N_POINTS)  # normalised time t / T
POWERS = np.stack([S**k for k in range(1, ORDER + 1)], axis=1)  # (n_points, 5)


def methods(n_steps: int, seed: int) -> dict[str, Callable[[], Generalizer]]:
    """Fresh, unfitted models by table name (thesis labels)."""
    return {
        "KR": KernelRegression,
        "LWR": lambda: LocallyWeightedRegression(local_model="constant", seed=seed),
        "LWR (linear)": lambda: LocallyWeightedRegression(seed=seed),
        "GPR-se": lambda: GaussianProcess("se"),
        "GPR-dot": lambda: GaussianProcess("dot"),
        "SVR": SupportVectorRegression,
        "MDN (entropy)": lambda: MDN(n_steps=n_steps, seed=seed),
        "MDN (NLL only)": lambda: MDN(n_steps=n_steps, entropy_weight=0.0, seed=seed),
    }


#: Methods of fig. 4.5, for the rank of the MDN (the extra LWR and MDN rows are ours).
FIGURE_METHODS = ("KR", "LWR", "GPR-se", "GPR-dot", "SVR", "MDN (entropy)")
#: Calibration rows (not in the figure): what a learned model must beat.
REFERENCES: dict[str, Callable[[], Generalizer]] = {
    "nearest demonstration": NearestDemonstration,
    "straight line (zero weights)": ZeroWeights,
}


def trajectory_errors(vmp: VMP, weights: np.ndarray, truth: np.ndarray) -> np.ndarray:
    """(m,) RMSE of the VMP trajectories of weights (m, N) through each truth's start and goal.

    Args:
        vmp: A fitted 1-D VMP (its start and goal are overwritten).
        weights: (m, N) predicted weights.
        truth: (m, n_points) true polynomials on :data:`S`.
    """
    errors = np.empty(len(truth))
    for i, (w, y) in enumerate(zip(weights, truth, strict=True)):
        vmp.set_start(y[:1])
        vmp.set_goal(y[-1:])
        generated = vmp.mean_for_weights(w[None, :], 1.0 - S)[0, :, 0]  # phase x = 1 - s
        errors[i] = np.sqrt(np.mean((generated - y) ** 2))
    return errors


def one_run(rng: np.random.Generator, n_steps: int, model_seed: int) -> tuple[dict[str, float], dict]:
    """Errors of every method (and of the VMP's own fit) on one draw of polynomials."""
    coefficients = rng.uniform(-1.0, 1.0, (N_TRAIN + N_TEST, ORDER))
    curves = coefficients @ POWERS.T  # (n, n_points)
    demos = [(S, y[:, None]) for y in curves]
    vmp = VMP(1, n_kernels=N_KERNELS, elementary="linear").fit(demos[:N_TRAIN])
    weights = vmp.demo_weights(demos)  # (n, N)
    train, test = slice(0, N_TRAIN), slice(N_TRAIN, None)
    errors = {
        "VMP fit of the true weights": float(trajectory_errors(vmp, weights[test], curves[test]).mean())
    }
    example: dict[str, np.ndarray] = {"truth": curves[N_TRAIN]}
    for name, make in {**methods(n_steps, model_seed), **REFERENCES}.items():
        model = make().fit(coefficients[train], weights[train])
        predicted = model.most_probable(coefficients[test])
        errors[name] = float(trajectory_errors(vmp, predicted, curves[test]).mean())
        if name in REFERENCES:
            continue
        vmp.set_start(curves[N_TRAIN, :1])
        vmp.set_goal(curves[N_TRAIN, -1:])
        example[name] = vmp.mean_for_weights(predicted[:1], 1.0 - S)[0, :, 0]
    return errors, example


def plot(errors: dict[str, list[float]], example: dict[str, np.ndarray]) -> plt.Figure:
    """Box plot of the per-run errors, and one test polynomial with every method's trajectory."""
    figure, (boxes, curves) = plt.subplots(1, 2, figsize=(13, 4.8), width_ratios=(1.6, 1))
    names = [name for name in errors if name not in ("VMP fit of the true weights", *REFERENCES)]
    boxes.boxplot([errors[name] for name in names], tick_labels=names)
    boxes.set_yscale("log")
    boxes.set_ylabel("mean trajectory RMSE on the test polynomials")
    plt.setp(boxes.get_xticklabels(), rotation=30, ha="right")
    floor = float(np.mean(errors["VMP fit of the true weights"]))
    boxes.axhline(floor, color="grey", linestyle=":", label="VMP fit of the true weights")
    boxes.legend(loc="upper right")
    boxes.set_title(f"Polynomial fitting ({len(errors[names[0]])} runs, {N_TRAIN} train / {N_TEST} test)")
    curves.plot(S, example["truth"], "k", linewidth=3, label="true polynomial")
    for name in names:
        curves.plot(S, example[name], linewidth=1.2, label=name)
    curves.set_xlabel("s = t / T")
    curves.set_ylabel("y")
    curves.set_title("A test polynomial of the first run")
    curves.legend(fontsize=7)
    figure.tight_layout()
    return figure


def run(seed: int, out: Path, quick: bool, progress: ProgressCallback | None = None) -> Report:
    """Run the polynomial test; ``quick`` = 2 runs and 300 MDN steps (instead of 60 and 2000)."""
    n_runs = QUICK_RUNS if quick else FULL_RUNS
    n_steps = QUICK_STEPS if quick else FULL_STEPS
    errors: dict[str, list[float]] = {}
    example: dict[str, np.ndarray] = {}
    start = time.perf_counter()
    with one_torch_thread():
        with progress_bar("polynomial runs", n_runs, progress) as advance, warnings.catch_warnings():
            warnings.simplefilter("ignore", ConvergenceWarning)  # GP bounds hit on noise-free data
            for index in range(n_runs):
                rng = np.random.default_rng([seed, index])
                model_seed = int(rng.integers(2**31))
                run_errors, run_example = one_run(rng, n_steps, model_seed)
                for name, value in run_errors.items():
                    errors.setdefault(name, []).append(value)
                example = example or run_example
                advance()

    report = Report("polynomial", seed, quick)
    means = {name: float(np.mean(values)) for name, values in errors.items()}
    for name, value in means.items():
        note = f"std {np.std(errors[name]):.2g} over {n_runs} runs"
        report.add(name, "mean trajectory RMSE", value, None, note)
    ranking = sorted(FIGURE_METHODS, key=means.__getitem__)
    report.add(
        "MDN (entropy) among the fig. 4.5 methods",
        "rank (1 = lowest error)",
        ranking.index("MDN (entropy)") + 1,
        2.0,
        "thesis: 'except for the GPR with DPKs, MDN outperforms all other methods'",
    )
    report.notes += [
        "Fig. 4.5 is a plot without numbers in the text: the thesis column is '-' except for the "
        "MDN's rank, which the text states.",
        "Polynomials a_k ~ U(-1, 1), k = 1..5, from a seeded generator; VMP: 1-D, 20 kernels, linear "
        "elementary through the true start and goal; error = RMSE over 100 points per test "
        "polynomial, averaged over the 20 test polynomials, then over the runs.",
        "LWR uses constant local models (the thesis's eq. 2.45); with linear local models it "
        "reproduces this exactly linear mapping, so that row is listed apart.",
        f"MDN: K = 3, DenseTrunk(40, 20), Adam lr 1e-3, {n_steps} full-batch steps, standardised "
        "data; most probable weights. With one mode only, the entropy cost splits the 30 pairs "
        "over the three components, each fitted on about a third of them.",
        "GPR-se fits its length scale by maximum marginal likelihood; on these noise-free, exactly "
        "linear data it stretches towards its upper bound and becomes nearly linear, so it also "
        "beats the MDN here, unlike in the thesis's fig. 4.5.",
        f"Ranking of the fig. 4.5 methods: {', '.join(ranking)}.",
        f"Run time {time.perf_counter() - start:.0f} s.",
    ]
    report.data = {
        "errors_per_run": errors,
        "n_runs": n_runs,
        "n_train": N_TRAIN,
        "n_test": N_TEST,
        "mdn_steps": n_steps,
        "ranking": ranking,
    }
    report.figure = plot(errors, example)
    return report
