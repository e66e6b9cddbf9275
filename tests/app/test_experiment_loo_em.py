"""`vmp-studio experiment loo-em --quick`: runs, prints its table, writes results.json and plot.png."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
import torch

from app.experiments.report import run_experiment


def test_loo_em_quick_writes_the_reported_fields(tmp_path: Path) -> None:
    threads = torch.get_num_threads()
    try:
        report = run_experiment("loo-em", seed=0, out=tmp_path, quick=True)
    finally:
        torch.set_num_threads(threads)
    results = json.loads((tmp_path / "results.json").read_text())
    assert (tmp_path / "plot.png").stat().st_size > 10_000
    assert results["name"] == "loo-em" and results["quick"] is True and results["seed"] == 0
    rows = {(row["method"], row["metric"]): row for row in results["rows"]}
    assert len(rows) == len(report.rows) == 7
    em, loo = rows[("EM (4.3-4.4)", "mean abs error")], rows[("LOO-EM (4.5)", "mean abs error")]
    assert (em["thesis"], loo["thesis"]) == (2.6, 0.7)
    data = results["data"]
    assert data["setup"]["n_runs"] == 3
    assert len(data["errors"]["em"]) == len(data["errors"]["loo"]) == 3
    assert em["ours"] == pytest.approx(sum(data["errors"]["em"]) / 3) == data["mean_error"]["em"]
    # measured (seed 0, quick): EM 0.431, LOO-EM 0.111, all 3 LOO-EM runs separate the branches
    assert loo["ours"] < em["ours"]
    assert rows[("EM / LOO-EM", "error ratio")]["ours"] > 1.0
    assert all(set(row) == {"method", "metric", "ours", "thesis", "note"} for row in results["rows"])
