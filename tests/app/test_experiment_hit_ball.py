"""Quick run of the hit-ball experiment (fig. 4.9): every check is a MuJoCo rollout.

Quick size: 10 demonstrations, 16 reference hits, 2 validation and 4 test targets, 2 samples,
300 MDN steps. Four targets make success rates too coarse to order methods, so the test checks
what holds at any size: the targets are reachable and on the table, the reported share near a
training stop is what the stops give, each baseline's Sigma is its validation best, success
never falls with more samples, replaying the nearest demonstration reproduces its training stop
(so its mode success cannot exceed that share), and the MDN's mode lands nearer the targets than
the straight line and than uniform random weights. Measured, seeds 0 / 1 / 2: mean distance [m]
of the stop from the target for the MDN's mode 0.38 / 0.26 / 0.43, the straight line 1.02 /
0.92 / 1.28, the first uniform sample 1.35 / 1.35 / 1.09; about 45 s of CPU in all.
"""

from __future__ import annotations

import itertools
import json
from pathlib import Path

import matplotlib.image
import numpy as np
from scipy.spatial.distance import cdist

from app.experiments import hit_ball
from app.experiments.report import write


def test_targets_are_reachable_sigma_is_the_validation_best_and_the_mdn_beats_the_references(
    tmp_path: Path,
) -> None:
    report = hit_ball.run(seed=0, out=tmp_path, quick=True)
    write(report, tmp_path)
    data = json.loads((tmp_path / "results.json").read_text())["data"]
    settings = hit_ball.QUICK
    train = np.asarray(data["demonstrations"]["stops"])
    reference = np.asarray(data["reference_stops"])
    assert (len(train), len(reference)) == (settings.n_train, settings.n_reference)
    (x0, x1), (y0, y1) = hit_ball.TABLE
    for batch in (train, reference, *map(np.asarray, data["mode_stops"].values())):
        x, y = batch.T
        assert np.all((x0 < x) & (x < x1) & (y0 < y) & (y < y1))  # the borders keep the ball

    r, targets = data["ball_radius"], data["targets"]
    for split, n in (("test", settings.n_test), ("validation", settings.n_validation)):
        points = np.asarray(targets[split])
        x, y = points.T
        assert len(points) == n and np.all((x0 + r <= x) & (x <= x1 - r) & (y0 + r <= y) & (y <= y1 - r))
        assert np.all(cdist(points, reference).min(axis=1) < hit_ball.RADIUS)  # a reference hit got there
        share = float(np.mean(cdist(points, train).min(axis=1) < hit_ball.RADIUS))
        assert 0.0 <= share <= 1.0 and share == targets["share_within_10cm_of_a_training_stop"][split]

    sweep = data["sigma_sweep"]
    for name in hit_ball.SWEPT:
        curves = sweep["validation_success_by_samples"][name]
        assert set(curves) == set(sweep["candidates_cm2"])
        assert curves[sweep["chosen"][name]][-1] == max(curve[-1] for curve in curves.values())
    test_curves = [curve for by_radius in data["success_by_samples"].values() for curve in by_radius.values()]
    for curve in [
        *test_curves,
        *(c for by_sigma in sweep["validation_success_by_samples"].values() for c in by_sigma.values()),
    ]:
        # success with s samples = some of the first s succeeds: it cannot fall as s grows
        assert len(curve) == settings.max_samples and all(a <= b for a, b in itertools.pairwise(curve))

    nearest = np.asarray(data["mode_stops"][hit_ball.NEAREST])
    assert np.all(cdist(nearest, train).min(axis=1) < 1e-6)  # a replayed demonstration stops where it did
    assert (
        np.mean(data["success_mode"][hit_ball.NEAREST])
        <= targets["share_within_10cm_of_a_training_stop"]["test"]
    )
    mode, first = data["mean_distance"]["mode"], data["mean_distance"]["first_sample"]
    assert mode[hit_ball.MDN_NAME] < min(first["uniform"], mode[hit_ball.STRAIGHT])
    assert matplotlib.image.imread(tmp_path / "plot.png").ndim == 3
    assert report.figure is not None and len(report.figure.axes) == 3
