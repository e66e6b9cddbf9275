"""The polynomial experiment (fig. 4.5) in its quick form: outputs and their fields."""

from __future__ import annotations

import json
import math
from pathlib import Path

from app.experiments.polynomial import FIGURE_METHODS, QUICK_RUNS, QUICK_STEPS
from app.experiments.report import run_experiment


def test_quick_run_writes_results_and_plot(tmp_path: Path) -> None:
    report = run_experiment("polynomial", 0, tmp_path, True)
    results = json.loads((tmp_path / "results.json").read_text())
    assert (tmp_path / "plot.png").stat().st_size > 0
    assert results["name"] == "polynomial" and results["seed"] == 0 and results["quick"] is True
    assert results["data"]["n_runs"] == QUICK_RUNS and results["data"]["mdn_steps"] == QUICK_STEPS
    rows = {row["method"]: row for row in results["rows"]}
    for method in (*FIGURE_METHODS, "MDN (NLL only)", "VMP fit of the true weights"):
        row = rows[method]
        assert row["metric"] == "mean trajectory RMSE" and row["thesis"] is None
        assert math.isfinite(row["ours"]) and row["ours"] >= 0
        assert len(results["data"]["errors_per_run"][method]) == QUICK_RUNS
    rank = rows["MDN (entropy) among the fig. 4.5 methods"]
    assert rank["thesis"] == 2.0 and 1 <= rank["ours"] <= len(FIGURE_METHODS)
    # the VMP represents a polynomial far better than any learned mapping predicts it
    assert rows["VMP fit of the true weights"]["ours"] < 1e-3
    assert rows["GPR-dot"]["ours"] < rows["KR"]["ours"]  # appendix A: the DPK fits a linear map
    assert any("without numbers" in note for note in report.notes)
