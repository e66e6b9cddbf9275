"""Quick run of the random-obstacles experiment (fig. 4.6)."""

from __future__ import annotations

import json
from dataclasses import replace
from pathlib import Path

from app.experiments.random_obstacles import METHODS, MIXTURES, QUICK, run
from app.experiments.report import run_experiment


def test_quick_run_writes_table_json_and_plot(tmp_path: Path) -> None:
    report = run_experiment("random-obstacles", 0, tmp_path, True)
    payload = json.loads((tmp_path / "results.json").read_text())
    assert (tmp_path / "plot.png").stat().st_size > 10_000
    assert payload["name"] == "random-obstacles" and payload["quick"] is True
    assert len(payload["rows"]) == 2 * (len(METHODS) + 1 + len(MIXTURES)) == len(report.rows)
    assert all(0.0 <= row["ours"] <= 1.0 for row in payload["rows"])
    thesis = {row["method"]: row["thesis"] for row in payload["rows"]}
    assert thesis["GPR, 20 demos"] == thesis["SVR, 40 demos"] == 0.30  # "below 30 %"
    assert thesis["MDN NLL+entropy+failure, 20 demos"] is None  # the thesis has 100 and 300 only
    assert set(payload["data"]["success"]) == {"20", "40"}
    assert payload["data"]["demonstrator"]["demo_weights_success"] == 1.0
    # the most probable mean is one of the K means: "solved by one of the modes" bounds the mode's rate
    for size, rates in payload["data"]["solved_by_one_of_the_modes"].items():
        for name in MIXTURES:
            assert rates[name][0] >= payload["data"]["success"][size][name][0]


def test_the_result_does_not_depend_on_the_number_of_worker_processes(tmp_path: Path) -> None:
    small = replace(QUICK, sizes=(20,), n_steps=20)
    alone = run(0, tmp_path, True, settings=small)
    spread = run(0, tmp_path, True, settings=replace(small, workers=2))
    assert alone.data["success"] == spread.data["success"]
