"""Quick run of the hit-ball experiment (fig. 4.9)."""

from __future__ import annotations

import itertools
import json
from pathlib import Path

from app.experiments import hit_ball
from app.experiments.report import write


def test_quick_run_writes_table_json_and_plot(tmp_path: Path) -> None:
    report = hit_ball.run(seed=0, out=tmp_path, quick=True)
    write(report, tmp_path)
    payload = json.loads((tmp_path / "results.json").read_text())
    assert (tmp_path / "plot.png").stat().st_size > 10_000
    assert payload["name"] == "hit-ball" and payload["quick"] is True
    modes = {row["method"]: row for row in payload["rows"] if row["metric"] == "success rate (mode)"}
    assert set(modes) == set(hit_ball.MODELS) and modes["MDN entropy"]["thesis"] == 0.15
    data = payload["data"]
    for name in hit_ball.METHODS:
        for curve in data["success_by_samples"][name].values():
            assert len(curve) == hit_ball.QUICK.max_samples and all(
                a <= b for a, b in itertools.pairwise(curve)
            )
    stops = data["demonstrations"]["stops"]
    assert len(stops) == hit_ball.QUICK.n_train + hit_ball.QUICK.n_test
    assert isinstance(data["mdn_above_all_baselines"], bool)
