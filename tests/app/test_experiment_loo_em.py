"""`vmp-studio experiment loo-em --quick` (fig. 4.2): LOO-EM finds the association plain EM misses.

Measured (seed 0, quick: 3 runs, 16 points): per run, EM's mean absolute error 0.360 / 0.656 /
0.301 against LOO-EM's 0.116 / 0.252 / 0.112 from the same initial association; EM stops after
2 / 2 / 1 rounds with its random association (each MLP expert fits whatever it is given),
LOO-EM takes 5 / 5 / 4 and separates the two branches in runs 0 and 2; EM never does.
Calibration (fixed by the data): the nearest training input's output 0.556, zero output 1.93;
EM's mean error 0.44 / 0.24 / 0.18 and LOO-EM's 0.16 / 0.18 / 0.16 for seeds 0 / 1 / 2.
"""

from __future__ import annotations

import json
from pathlib import Path

import matplotlib.image
import numpy as np
import pytest
import torch

from app.experiments import loo_em
from app.experiments.report import run_experiment


def test_loo_em_beats_em_from_the_same_initial_associations(tmp_path: Path) -> None:
    threads = torch.get_num_threads()
    report = run_experiment("loo-em", seed=0, out=tmp_path, quick=True)
    assert torch.get_num_threads() == threads  # it trains on one thread and gives the others back
    data = json.loads((tmp_path / "results.json").read_text())["data"]
    errors, separates, rounds = data["errors"], data["separates"], data["iterations"]
    assert len(errors["em"]) == len(errors["loo"]) == data["setup"]["n_runs"] == 3
    # paired by run: the same data and the same random initial association
    assert all(loo < 0.5 * em for em, loo in zip(errors["em"], errors["loo"], strict=True))
    assert not any(separates["em"]) and sum(separates["loo"]) >= 2
    assert max(rounds["em"]) < min(rounds["loo"])  # plain EM keeps its first association
    rows = {(row.method, row.metric): row.ours for row in report.rows}
    assert rows[("EM (4.3-4.4)", "mean abs error")] == pytest.approx(sum(errors["em"]) / 3)
    assert rows[("EM / LOO-EM", "error ratio")] == pytest.approx(sum(errors["em"]) / sum(errors["loo"]))
    # the nearest-input reference, recomputed: each test x answers the output of the nearest training x
    nearest, zero = loo_em.REFERENCES
    x, test = loo_em.data(loo_em.QUICK)
    closest = x[np.abs(test[:, None] - x[None]).argmin(axis=1)]
    assert rows[(nearest, "mean abs error")] == pytest.approx(
        np.mean(np.abs(loo_em.mapping(closest) - loo_em.mapping(test)))
    )
    assert rows[(zero, "mean abs error")] == pytest.approx(np.mean(np.abs(loo_em.mapping(test))))
    # both mixtures of experts learn more than remembering the nearest sample
    assert max(np.mean(errors["em"]), np.mean(errors["loo"])) < rows[(nearest, "mean abs error")]
    assert matplotlib.image.imread(tmp_path / "plot.png").ndim == 3
    assert report.figure is not None and len(report.figure.axes) == 4
