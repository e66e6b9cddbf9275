"""Quick run of the docking experiment (fig. 4.7)."""

from __future__ import annotations

import itertools
import json
from pathlib import Path

from app.experiments.docking import METHODS
from app.experiments.report import run_experiment


def test_quick_run_writes_table_json_and_plot(tmp_path: Path) -> None:
    run_experiment("docking", 0, tmp_path, True)
    payload = json.loads((tmp_path / "results.json").read_text())
    assert (tmp_path / "plot.png").stat().st_size > 10_000
    assert payload["name"] == "docking" and payload["quick"] is True
    modes = {row["method"]: row for row in payload["rows"] if row["metric"] == "success rate (mode)"}
    assert set(modes) == set(METHODS) and modes["MDN NLL+entropy"]["thesis"] == 0.29
    curves = payload["data"]["success_by_samples"]
    for name in METHODS:
        curve = curves[name][0]
        assert len(curve) == 3 and all(a <= b for a, b in itertools.pairwise(curve))
    assert payload["data"]["demonstrator"]["demo_weights_success"] == 1.0
