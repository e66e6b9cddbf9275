"""Quick run of the docking experiment (fig. 4.7): what the trained models add to copying a demo.

Measured (quick: 30 demonstrations, 300 MDN steps, 20 held-out tasks, 3 samples), seed 0 / 1 / 2:
mode success MDN NLL 0.45 / 0.55 / 0.60, MDN NLL+entropy 0.35 / 0.45 / 0.35, GPR 0.40 / 0.60 /
0.65; nearest demonstration 0.15 / 0.30 / 0.10; straight line 0.05 / 0.00 / 0.05. Which trained
model leads changes with the seed at this size, so only the relations to the two references
and the demonstrator are tested.
"""

from __future__ import annotations

import itertools
import json
from pathlib import Path

import matplotlib.image

from app.experiments.docking import (
    AUTHOR_SIZE,
    AUTHOR_TEN,
    FULL,
    METHODS,
    NEAREST,
    QUICK,
    STRAIGHT,
    THESIS_MODE,
    THESIS_SIZE,
    _add_rows,
)
from app.experiments.report import Report, run_experiment


def test_trained_models_beat_the_nearest_demonstration_and_more_samples_never_hurt(tmp_path: Path) -> None:
    report = run_experiment("docking", 0, tmp_path, True)
    data = json.loads((tmp_path / "results.json").read_text())["data"]
    assert data["demonstrator"]["demo_weights_success"] == 1.0  # every demonstration docks
    (size,) = QUICK.sizes
    mode = {name: value for name, (value,) in data["success_mode"][str(size)].items()}
    curves = {name: curve for name, (curve,) in data["success_by_samples"][str(size)].items()}
    assert mode[NEAREST] >= mode[STRAIGHT]
    for name in METHODS:
        # learning adds to remembering: every trained model beats the copied nearest demonstration
        assert mode[name] > mode[NEAREST] + 0.1, name
        assert curves[name][-1] > curves[NEAREST][-1] + 0.1, name
    for name, curve in curves.items():
        # success with s samples = some of the first s succeeds: it cannot fall as s grows
        assert len(curve) == QUICK.max_samples and all(a <= b for a, b in itertools.pairwise(curve)), name
    assert matplotlib.image.imread(tmp_path / "plot.png").ndim == 3
    assert report.figure is not None and len(report.figure.axes) == 1 + 8  # curves + 8 example tasks


def test_reference_figures_sit_on_their_training_sizes() -> None:
    report = Report("docking", 0, False)
    curves = [[0.1] * FULL.max_samples]
    for size in FULL.sizes:
        for name in (*METHODS, NEAREST):
            _add_rows(report, FULL, size, name, [0.1], curves)
    thesis = {(row.method, row.metric): row.thesis for row in report.rows if row.thesis is not None}
    author = {(row.method, row.metric): row.author for row in report.rows if row.author is not None}
    ((name, value),) = THESIS_MODE.items()
    assert thesis == {(f"{name}, {THESIS_SIZE} demos", "success rate (mode)"): value}
    assert author == {
        (f"{name}, {AUTHOR_SIZE} demos", "success rate (10 samples)"): value
        for name, value in AUTHOR_TEN.items()
    }
