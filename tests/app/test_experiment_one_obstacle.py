"""The one-obstacle experiment (fig. 4.1 / 4.4) in its quick form, and its task geometry.

Measured (quick: one demo set per setting, 400 MDN steps), seed 0 / seed 1: modes recovered by
5 samples, GPR 0.07 / 0.08, MDN (entropy) 0.84 / 0.94, raw units NLL only 0.37 / 0.32 and
entropy 0.67 / 0.58; component imbalance of the raw NLL-only MDN 0.998 / 0.998 (collapsed), of
the entropy MDNs below 0.001; most probable success between the goal groups of the multiple
models, GPR 0.50 / 0.53, raw NLL only 0.17 / 0.41, MDN (entropy) 1.00 / 1.00. Seed 0: the
straight line (zero shape weights) reaches 0.00 of the goals of the multiple modes and 0.44 of
the multiple models; the trained models' most probable weights 0.14-1.00 and 0.90-1.00. The
nearest demonstration's weights reach 1.00 in both settings (seeds 0, 1, 2): these tasks are
solved by remembering the demonstrations, and what a learned model adds is both modes (the
nearest demonstration, deterministic, recovers 0.50 of them).
"""

from __future__ import annotations

import json
from pathlib import Path

import matplotlib.image
import numpy as np

from app.experiments.one_obstacle import (
    LEFT,
    MIDDLE,
    NEAREST,
    RAW_ENTROPY,
    RAW_NLL,
    RIGHT,
    SETTINGS,
    STRAIGHT,
    USAGE,
    clearance,
    make_demos,
    passing_side,
    succeeded,
)
from app.experiments.report import run_experiment

MODE, EACH = "success rate (most probable)", "success rate (each of 5 samples)"
ANY, RECOVERED = "success with 5 samples (any)", "modes recovered by 5 samples (share)"


def test_seeded_demos_show_both_sides_and_clear_the_obstacle() -> None:
    for setting in SETTINGS:
        goals, sides, paths = make_demos(setting, np.random.default_rng(0))
        assert np.all(clearance(paths) > 0.05)
        assert np.array_equal(passing_side(paths, goals), sides)
        assert set(sides.tolist()) == {LEFT, RIGHT}
    _, sides, _ = make_demos("modes", np.random.default_rng(0))
    assert np.mean(sides == LEFT) == 0.7  # the imbalanced modes


def test_straight_line_through_the_obstacle_fails() -> None:
    line = np.linspace([0.0, 0.0], [0.0, 2.0], 50)[None]
    assert not succeeded(line, np.array([[0.0, 2.0]]))[0]


def test_entropy_keeps_both_modes_and_both_models_where_gpr_and_nll_lose_one(tmp_path: Path) -> None:
    report = run_experiment("one-obstacle", 0, tmp_path, True)
    results = json.loads((tmp_path / "results.json").read_text())
    rows = {(row["method"], row["metric"]): row["ours"] for row in results["rows"]}

    def rate(name: str, setting: str, metric: str) -> float:
        return rows[(f"{name}, multiple {setting}", metric)]

    for setting in SETTINGS:
        for name in ("GPR", "MDN (NLL only)", "MDN (entropy)", RAW_NLL, RAW_ENTROPY):
            each, any_of_5 = (rate(name, setting, metric) for metric in (EACH, ANY))
            assert each <= any_of_5  # one success among 5 samples is needed for "any"
            if setting == "modes":
                assert rate(name, setting, RECOVERED) <= any_of_5
        # GPR is deterministic (variance 0): its samples are its mean
        assert rate("GPR", setting, MODE) == rate("GPR", setting, EACH) == rate("GPR", setting, ANY)
    # every trained model beats the straight line, which runs into the obstacle for goals ahead
    line = results["data"]["straight_line_success"]
    assert line["modes"] == 0.0 and 0.0 < line["models"] < 1.0
    for setting in SETTINGS:
        assert rate(STRAIGHT, setting, MODE) == line[setting]
        for name in ("GPR", "MDN (NLL only)", "MDN (entropy)", RAW_NLL, RAW_ENTROPY):
            assert rate(name, setting, MODE) > line[setting] + 0.1, (setting, name)
            # remembering the nearest demonstration solves at least as many goals as any model
            assert rate(NEAREST, setting, MODE) >= rate(name, setting, MODE), (setting, name)
        # the references are deterministic: their samples are their mean
        for name in (NEAREST, STRAIGHT):
            assert rate(name, setting, MODE) == rate(name, setting, EACH) == rate(name, setting, ANY)
    # multiple modes: a deterministic model passes each query on one side, the entropy MDN samples
    # both (seed 0: GPR 0.07, entropy MDN 0.84; raw units: entropy 0.67, NLL only 0.37)
    assert rate("GPR", "modes", RECOVERED) <= 0.5 < rate("MDN (entropy)", "modes", RECOVERED)
    assert rate(NEAREST, "modes", RECOVERED) <= 0.5 < rate("MDN (entropy)", "modes", RECOVERED)
    assert rate(RAW_ENTROPY, "modes", RECOVERED) > rate(RAW_NLL, "modes", RECOVERED) + 0.2
    # model collapse in raw units without the entropy cost (seed 0: 0.998 / 0.999 against < 0.001)
    for setting in SETTINGS:
        assert rate(RAW_NLL, setting, USAGE) > 0.9
        assert rate(RAW_ENTROPY, setting, USAGE) < 0.1 and rate("MDN (entropy)", setting, USAGE) < 0.1
    # multiple models: between the two goal groups GPR averages the models (seed 0: 0.50), the
    # entropy MDN picks one (1.00), the collapsed raw NLL-only MDN averages them (0.17)
    middle = f"success rate (most probable), |goal x| < {MIDDLE}"
    assert rate("MDN (entropy)", "models", middle) > rate("GPR", "models", middle) + 0.3
    assert rate("MDN (entropy)", "models", middle) > rate(RAW_NLL, "models", middle) + 0.3
    assert matplotlib.image.imread(tmp_path / "plot.png").ndim == 3
    assert report.figure is not None and len(report.figure.axes) == 2 * 6  # demos + 5 models, 2 settings
