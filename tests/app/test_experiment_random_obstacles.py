"""Quick run of the random-obstacles experiment (fig. 4.6)."""

from __future__ import annotations

import json
from pathlib import Path

from app.experiments.random_obstacles import METHODS
from app.experiments.report import run_experiment


def test_quick_run_writes_table_json_and_plot(tmp_path: Path) -> None:
    report = run_experiment("random-obstacles", 0, tmp_path, True)
    payload = json.loads((tmp_path / "results.json").read_text())
    assert (tmp_path / "plot.png").stat().st_size > 10_000
    assert payload["name"] == "random-obstacles" and payload["quick"] is True
    assert len(payload["rows"]) == 2 * (len(METHODS) + 1) == len(report.rows)
    assert all(0.0 <= row["ours"] <= 1.0 for row in payload["rows"])
    thesis = {row["method"]: row["thesis"] for row in payload["rows"]}
    assert thesis["GPR, 20 demos"] == thesis["SVR, 40 demos"] == 0.30  # "below 30 %"
    assert thesis["MDN NLL+entropy+failure, 20 demos"] is None  # the thesis has 100 and 300 only
    assert set(payload["data"]["success"]) == {"20", "40"}
    assert payload["data"]["demonstrator"]["demo_weights_success"] == 1.0
