"""Quick run of the compliant-wiping experiment (fig. 5.13-5.14): one model fails, two recover.

Measured (quick settings, seeds 0-7): the push is detected 0.74-1.01 s after it starts; with one
model the stiffness stays at zero after the push (recovery_time null) in every seed; with two
models it is back above 90% 0.68-0.87 s after the push's end and the tracking error over the
last 2 s is 7.6-8.7 mm RMS, with no further alarm. About 11 s of CPU time on one core.
"""

from __future__ import annotations

import json
from pathlib import Path

from app.experiments import compliant_wiping
from app.experiments.report import EXPERIMENTS, write


def test_quick_run_recovers_with_two_models_and_not_with_one(tmp_path: Path) -> None:
    assert EXPERIMENTS["compliant-wiping"].module == "compliant_wiping"
    report = compliant_wiping.run(seed=0, out=tmp_path, quick=True)
    write(report, tmp_path)
    payload = json.loads((tmp_path / "results.json").read_text())
    assert payload["name"] == "compliant-wiping" and payload["quick"] is True
    assert (tmp_path / "plot.png").stat().st_size > 50_000
    data = payload["data"]
    one, two = data["one_model"], data["two_models"]
    for case in (one, two):
        assert {"recovery_time", "tracking_error_rms", "final_stiffness", "alarm_times"} <= set(case)
        assert case["min_stiffness_during_push"] == 0.0  # the push made the arm compliant
        assert case["detection_delay"] is not None and 0.0 < case["detection_delay"] < 2.0
    assert data["recovery_time"] == {"one_model": None, "two_models": two["recovery_time"]}
    assert data["tracking_error"]["two_models"] == two["tracking_error_rms"]
    assert one["recovery_time"] is None and one["final_stiffness"] == 0.0
    assert isinstance(two["recovery_time"], float) and 0.0 < two["recovery_time"] < 2.0
    assert two["final_stiffness"] == 1.0 and len(two["alarm_times"]) == 1
    assert two["tracking_error_rms"] < 0.015 < one["tracking_error_rms"]
    assert data["normal"]["tracking_error_rms"] < 0.015
    assert abs(data["normal"]["normal_force_mean"] - 8.0) < 0.5
    rows = {(row["method"], row["metric"]): row for row in payload["rows"]}
    assert rows[("one model", "returned to high stiffness (1 = yes)")]["ours"] == 0.0
    assert rows[("two models", "returned to high stiffness (1 = yes)")]["ours"] == 1.0
    assert rows[("two models", "recovery time [s]")]["ours"] == two["recovery_time"]
    assert ("one model", "recovery time [s]") not in rows
    assert all(row["thesis"] is None for row in payload["rows"])  # the thesis gives no numbers
    series = data["series"]["two_models"]
    assert len(series["time"]) == len(series["stiffness"]) > 100
