"""The one-obstacle experiment (fig. 4.1 / 4.4) in its quick form, and its task geometry."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np

from app.experiments.one_obstacle import (
    LEFT,
    RAW_ENTROPY,
    RAW_NLL,
    RIGHT,
    SETTINGS,
    USAGE,
    clearance,
    make_demos,
    passing_side,
    succeeded,
)
from app.experiments.report import run_experiment


def test_seeded_demos_show_both_sides_and_clear_the_obstacle() -> None:
    for setting in SETTINGS:
        goals, sides, paths = make_demos(setting, np.random.default_rng(0))
        assert np.all(clearance(paths) > 0.05)
        assert np.array_equal(passing_side(paths, goals), sides)
        assert set(sides.tolist()) == {LEFT, RIGHT}
    _, sides, _ = make_demos("modes", np.random.default_rng(0))
    assert np.mean(sides == LEFT) == 0.7  # the imbalanced modes


def test_straight_line_through_the_obstacle_fails() -> None:
    line = np.linspace([0.0, 0.0], [0.0, 2.0], 50)[None]
    assert not succeeded(line, np.array([[0.0, 2.0]]))[0]


def test_quick_run_writes_results_and_plot(tmp_path: Path) -> None:
    report = run_experiment("one-obstacle", 0, tmp_path, True)
    results = json.loads((tmp_path / "results.json").read_text())
    assert (tmp_path / "plot.png").stat().st_size > 0
    assert results["name"] == "one-obstacle" and results["quick"] is True
    methods = {row["method"] for row in results["rows"]}
    mdns = ("MDN (NLL only)", "MDN (entropy)", RAW_NLL, RAW_ENTROPY)
    for name in ("GPR", *mdns):
        assert {f"{name}, multiple modes", f"{name}, multiple models"} <= methods
    for row in results["rows"]:
        assert math.isfinite(row["ours"]) and 0.0 <= row["ours"] <= 1.0
    recovered = [row for row in results["rows"] if row["metric"].startswith("modes recovered")]
    assert len(recovered) == 5  # the thesis reads fig. 4.1/4.4 for its three models only
    assert sum(row["thesis"] is not None for row in recovered) == 3
    assert set(results["data"]["results"]) == {f"{s}/{m}" for s in SETTINGS for m in ("GPR", *mdns)}
    usage = {row["method"] for row in results["rows"] if row["metric"] == USAGE}
    assert usage == {f"{m}, multiple {s}" for s in SETTINGS for m in mdns}  # GPR has no components
    assert any(note.startswith("'raw units'") and "imbalance" in note for note in report.notes)
    assert any("seeded script" in note and "not drawn by a person" in note for note in report.notes)
