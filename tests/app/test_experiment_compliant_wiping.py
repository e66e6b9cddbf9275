"""Quick run of the compliant-wiping experiment (fig. 5.13-5.14): one model fails, two recover.

Measured (quick settings, seed 0): the push is detected 0.96 s after it starts and both runs go
limp (stiffness 0); with one model the stiffness stays at zero after the push, the sponge rests
off the board (normal-force RMS error 7.99 N for F_d = 8 N over the last 2 s, i.e. no contact)
and the hand is 215 mm RMS from the stroke; with two models the stiffness is back above 90%
0.68 s after the push's end, one alarm only, 8.1 mm RMS tracking (normal stiff wiping: 8.2 mm)
and 0.91 N force error. An earlier measurement over seeds 0-7 found the same picture (recovery
0.68-0.87 s with two models, none with one). About 11 s of CPU time on one core.
"""

from __future__ import annotations

import json
from pathlib import Path

import matplotlib.image
import pytest

from app.experiments import compliant_wiping
from app.experiments.report import write


def test_quick_run_recovers_with_two_models_and_not_with_one(tmp_path: Path) -> None:
    report = compliant_wiping.run(seed=0, out=tmp_path, quick=True)
    write(report, tmp_path)
    data = json.loads((tmp_path / "results.json").read_text())["data"]
    settings = compliant_wiping.QUICK
    one, two, normal = data["one_model"], data["two_models"], data["normal"]
    for case in (one, two):
        assert case["min_stiffness_during_push"] == 0.0  # the detected push made the arm compliant
        assert 0.0 < case["detection_delay"] < settings.push_duration  # detected during the push
    # one model: a dead lock, limp and off the board
    assert one["recovery_time"] is None and one["final_stiffness"] == 0.0
    assert one["normal_force_rms_error_last"] == pytest.approx(settings.target_force, abs=0.5)
    # two models: back to high stiffness soon after the push, tracking and pressing as before it
    assert 0.0 < two["recovery_time"] < settings.after_two - settings.tail
    assert two["final_stiffness"] == 1.0 and len(two["alarm_times"]) == 1
    assert two["tracking_error_rms"] < 1.5 * normal["tracking_error_rms"] < 0.1 * one["tracking_error_rms"]
    assert two["normal_force_rms_error_last"] < 0.25 * one["normal_force_rms_error_last"]
    # the stiff controller tracks F_d before any push
    assert normal["normal_force_mean"] == pytest.approx(settings.target_force, abs=0.5)
    rows = {(row.method, row.metric): row.ours for row in report.rows}
    assert rows[("two models", "recovery time [s]")] == two["recovery_time"]
    assert ("one model", "recovery time [s]") not in rows
    assert matplotlib.image.imread(tmp_path / "plot.png").ndim == 3
    assert report.figure is not None and len(report.figure.axes) == 10  # 5 panels per case
