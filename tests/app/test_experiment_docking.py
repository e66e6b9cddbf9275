"""Quick run of the docking experiment (fig. 4.7): trained models against the straight line.

Measured (quick: 30 demonstrations, 300 MDN steps, 20 held-out tasks), seed 0 / 1 / 2: mode
success MDN NLL 0.60 / 0.65 / 0.70, MDN NLL+entropy 0.60 / 0.55 / 0.50, GPR 0.65 / 0.75 / 0.45;
the straight line (zero shape weights) 0.10 / 0.10 / 0.05 (60 MDN steps, the former quick
size, left the MDNs at 0.05-0.20, no better than the line). Which model leads changes with the
seed at this size, so only the relations to the straight line and the demonstrator are tested.
"""

from __future__ import annotations

import itertools
import json
from pathlib import Path

import matplotlib.image

from app.experiments.docking import METHODS, QUICK
from app.experiments.report import run_experiment


def test_every_trained_model_beats_the_straight_line_and_more_samples_never_hurt(tmp_path: Path) -> None:
    report = run_experiment("docking", 0, tmp_path, True)
    data = json.loads((tmp_path / "results.json").read_text())["data"]
    assert data["demonstrator"]["demo_weights_success"] == 1.0  # every demonstration docks
    straight = data["straight_line_success"]
    for name in METHODS:
        (mode,), (curve,) = data["success_mode"][name], data["success_by_samples"][name]
        assert mode > straight + 0.3, name
        # success with s samples = some of the first s succeeds: it cannot fall as s grows
        assert len(curve) == QUICK.max_samples and all(a <= b for a, b in itertools.pairwise(curve))
        assert curve[-1] > straight + 0.3, name
    assert matplotlib.image.imread(tmp_path / "plot.png").ndim == 3
    assert report.figure is not None and len(report.figure.axes) == 1 + 8  # curves + 8 example tasks
