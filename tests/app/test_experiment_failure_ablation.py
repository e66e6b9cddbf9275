"""Quick run of the failure-cost ablation on random obstacles."""

from __future__ import annotations

import json
from pathlib import Path

from app.experiments.failure_ablation import VARIANTS
from app.experiments.report import run_experiment


def test_quick_run_scores_every_variant(tmp_path: Path) -> None:
    report = run_experiment("failure-ablation", 0, tmp_path, True)
    payload = json.loads((tmp_path / "results.json").read_text())
    assert (tmp_path / "plot.png").stat().st_size > 10_000
    assert len(payload["rows"]) == 2 * len(VARIANTS) == len(report.rows)
    assert set(payload["data"]["success"]) == set(VARIANTS)
    for variant in VARIANTS:
        (mode,), (solved,) = (
            payload["data"]["success"][variant],
            payload["data"]["solved_by_one_of_the_modes"][variant],
        )
        assert 0.0 <= mode <= solved <= 1.0  # the mode is one of the K means
    thesis = {
        row["method"]: row["thesis"] for row in payload["rows"] if row["metric"] == "success rate (mode)"
    }
    assert thesis["eq. 4.18 as printed"] == 0.82 and thesis["bounded, mixing only (default)"] is None
