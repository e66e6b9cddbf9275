"""The polynomial experiment (fig. 4.5) in its quick form: what each method makes of a linear map.

Measured (quick: 2 runs, 300 MDN steps), seed 0 / 1 / 2: the VMP fit of the true weights
1.58e-5 / 1.58e-5 / 1.91e-5 (the floor); GPR-dot and LWR with linear local models reach it to
0.1 % (the mapping is exactly linear, appendix A); MDN (entropy) 0.070 / 0.074 / 0.068, KR
0.18 / 0.17 / 0.19, LWR (constant) 0.26 / 0.27 / 0.31; SVR 0.078 / 0.094 / 0.10 is too close
to the MDN to order at this size. Calibration: the nearest training polynomial's weights
0.15 / 0.18 / 0.17 (KR is no better), zero weights (the straight line) 0.27 / 0.27 / 0.32
(constant LWR is barely better).
"""

from __future__ import annotations

import json
from pathlib import Path

import matplotlib.image
import pytest

from app.experiments.polynomial import FIGURE_METHODS, QUICK_RUNS, REFERENCES
from app.experiments.report import run_experiment

FLOOR = "VMP fit of the true weights"


def test_linear_methods_reach_the_vmp_floor_and_the_mdn_beats_kr_and_lwr(tmp_path: Path) -> None:
    report = run_experiment("polynomial", 0, tmp_path, True)
    results = json.loads((tmp_path / "results.json").read_text())
    per_run = results["data"]["errors_per_run"]
    error = {name: sum(values) / QUICK_RUNS for name, values in per_run.items()}
    assert all(len(values) == QUICK_RUNS for values in per_run.values())
    # the VMP represents a quintic almost exactly: every learned error is measured against this
    assert error[FLOOR] < 1e-4
    for linear in ("GPR-dot", "LWR (linear)"):
        assert error[linear] == pytest.approx(error[FLOOR], rel=1e-2)
    assert error["MDN (entropy)"] < 0.5 * min(error["KR"], error["LWR"])
    nearest, line = REFERENCES
    assert error["MDN (entropy)"] < 0.6 * error[nearest]  # the MDN learns more than it remembers
    assert error[nearest] < 0.8 * error[line]
    rank = {row.method: row.ours for row in report.rows}["MDN (entropy) among the fig. 4.5 methods"]
    assert rank == 1 + sum(error[name] < error["MDN (entropy)"] for name in FIGURE_METHODS)
    assert matplotlib.image.imread(tmp_path / "plot.png").ndim == 3
