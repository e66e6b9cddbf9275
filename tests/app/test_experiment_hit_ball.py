"""Quick run of the hit-ball experiment (fig. 4.9): every check is a MuJoCo rollout.

Measured (quick: 10 demonstrations, 4 targets, 2 samples, 300 MDN steps), seed 0 / 1: mean
distance [m] of the ball's stop from the target for the most probable weights, MDN 0.17 /
0.71, GPR 0.58 / 1.01, SVR 1.06 / 1.20; for the first uniform random sample 1.51 / 1.43.
With 60 MDN steps (the former quick size) the MDN's mode stopped 1.21 / 1.07 m away, no
better than the baselines. Four targets make success rates too coarse to order, so the test
compares distances.
"""

from __future__ import annotations

import itertools
import json
from pathlib import Path

import matplotlib.image
import numpy as np

from app.experiments import hit_ball
from app.experiments.report import write


def test_stops_stay_on_the_table_and_the_mdn_lands_nearest_the_targets(tmp_path: Path) -> None:
    report = hit_ball.run(seed=0, out=tmp_path, quick=True)
    write(report, tmp_path)
    data = json.loads((tmp_path / "results.json").read_text())["data"]
    settings = hit_ball.QUICK
    (x0, x1), (y0, y1) = hit_ball.TABLE
    for batch in (data["demonstrations"]["stops"], *data["mode_stops"].values()):
        x, y = np.asarray(batch).T
        assert np.all((x0 < x) & (x < x1) & (y0 < y) & (y < y1))  # the borders keep the ball
    assert len(data["demonstrations"]["stops"]) == settings.n_train + settings.n_test
    mode, first = data["mean_distance"]["mode"], data["mean_distance"]["first_sample"]
    for name in hit_ball.MODELS:
        assert mode[name] < first["uniform"], name  # every trained model beats random weights
    assert mode["MDN entropy"] < min(mode["GPR"], mode["SVR"])
    assert mode["MDN entropy"] < 0.5 * first["uniform"]
    for name in hit_ball.METHODS:
        for curve in data["success_by_samples"][name].values():
            # success with s samples = some of the first s succeeds: it cannot fall as s grows
            assert len(curve) == settings.max_samples and all(a <= b for a, b in itertools.pairwise(curve))
    assert matplotlib.image.imread(tmp_path / "plot.png").ndim == 3
    assert report.figure is not None and len(report.figure.axes) == 2
