"""The polynomial experiment (fig. 4.5) in its quick form: what each method makes of a linear map.

Measured (quick: 2 runs, 300 MDN steps), seed 0 / seed 1: the VMP fit of the true weights
3.75e-5 / 3.73e-5 (the floor); GPR-dot and LWR with linear local models reach it to 0.1 %
(the mapping is exactly linear, appendix A); MDN (entropy) 0.074 / 0.068, KR 0.18 / 0.17,
LWR (constant) 0.26 / 0.27; SVR 0.078 / 0.094 is too close to the MDN to order at this size.
"""

from __future__ import annotations

import json
from pathlib import Path

import matplotlib.image
import pytest

from app.experiments.polynomial import FIGURE_METHODS, QUICK_RUNS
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
    rank = {row.method: row.ours for row in report.rows}["MDN (entropy) among the fig. 4.5 methods"]
    assert rank == 1 + sum(error[name] < error["MDN (entropy)"] for name in FIGURE_METHODS)
    assert matplotlib.image.imread(tmp_path / "plot.png").ndim == 3
