"""Quick run of the compliant-wiping experiment (fig. 5.13-5.14): one model fails, two recover,
on the training push and on held-out pushes the second model never saw.

Measured (quick settings). Training push, seeds 0 / 1 / 2: detected 0.96 / 0.69 / 0.69 s into
it; one model stays limp (215 / 129 / 185 mm RMS tracking over the last 2 s, 8 N force error: no
contact); two models are back above 90% stiffness 0.68 / 0.79 / 0.79 s after the push, one
alarm, 8.1-8.6 mm (normal stiff wiping 8.2-8.9 mm). Held-out pushes (into the board, lifting it,
20 N along and into), seed 1: alarms 0.75 / 1.04 / 1.96 s into them, one model never recovers
(62-201 mm), two models recover 0.97 / 0.36 / 0.98 s after the push (8.0-8.6 mm); seed 0 the
same (the lifting push with two models recovers after a second alarm); seed 2's 20 N push is
not detected (both stay stiff). About 45 s of CPU time on one core (the three held-out pushes
cost 30 s).
"""

from __future__ import annotations

import json
from pathlib import Path

import matplotlib.image
import numpy as np
import pytest

from app.experiments import compliant_wiping
from app.experiments.report import write
from app.sim.grip import PERSON_FORCE, PERSON_REACH


def test_quick_run_recovers_with_two_models_and_not_with_one(tmp_path: Path) -> None:
    report = compliant_wiping.run(seed=0, out=tmp_path, quick=True)
    write(report, tmp_path)
    data = json.loads((tmp_path / "results.json").read_text())["data"]
    settings = compliant_wiping.QUICK
    one, two, normal = data["one_model"], data["two_models"], data["normal"]
    # the training push, as before the held-out evaluation
    for case in (one, two):
        assert case["min_stiffness_during_push"] == 0.0  # the detected push made the arm compliant
        assert 0.0 < case["detection_delay"] < settings.push_duration  # detected during the push
    # one model: a dead lock, limp and off the board
    assert one["recovery_time"] is None and one["final_stiffness"] == 0.0
    assert one["normal_force_rms_error_last"] == pytest.approx(settings.target_force, abs=0.5)
    # two models: back to high stiffness soon after the push, tracking and pressing as before it
    assert 0.0 < two["recovery_time"] < settings.after_two - settings.tail
    assert two["final_stiffness"] == 1.0 and len(two["alarm_times"]) == 1
    assert two["tracking_error_rms"] < 1.5 * normal["tracking_error_rms"]
    assert two["tracking_error_rms"] < 0.1 * one["tracking_error_rms"]
    assert two["normal_force_rms_error_last"] < 0.25 * one["normal_force_rms_error_last"]
    # the stiff controller tracks F_d before any push
    assert normal["normal_force_mean"] == pytest.approx(settings.target_force, abs=0.5)
    rows = {(row.method, row.metric): row.ours for row in report.rows}
    assert rows[("two models", "recovery time [s]")] == two["recovery_time"]
    assert ("one model", "recovery time [s]") not in rows

    # held-out pushes: a person's push within the studio's limits, other times, directions, forces
    held_out = data["held_out"]
    pushes = held_out["pushes"]
    assert len(pushes) == settings.held_out
    assert all(
        p["force"] <= PERSON_FORCE and np.linalg.norm(p["displacement"]) <= PERSON_REACH for p in pushes
    )
    one_cases, two_cases = held_out["one_model"]["cases"], held_out["two_models"]["cases"]
    for case in one_cases + two_cases:
        if case["recovery_time"] is not None:  # back to stiff after the person let go, never before
            assert case["compliant"] and case["recovery_time"] > 0.0
    # one model never gets out of a compliant phase; two models do at least as often
    assert not any(case["recovery_time"] is not None for case in one_cases)
    one_summary, two_summary = held_out["one_model"]["summary"], held_out["two_models"]["summary"]
    assert two_summary["recovered_share"] >= one_summary["recovered_share"]
    assert two_summary["tracking_error_rms_median"] < one_summary["tracking_error_rms_median"]
    for key, summary in (("one model", one_summary), ("two models", two_summary)):
        method = f"{key}, held-out pushes"
        assert rows[(method, "went compliant (share)")] == summary["compliant_share"]
        assert (
            rows[(method, "tracking error RMS, median [mm]")] == 1000.0 * summary["tracking_error_rms_median"]
        )

    assert matplotlib.image.imread(tmp_path / "plot.png").ndim == 3
    # 5 panels per case (fig. 5.13-5.14) and the held-out recovery times
    assert report.figure is not None and len(report.figure.axes) == 11
