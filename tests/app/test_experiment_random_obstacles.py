"""Quick run of the random-obstacles experiment (fig. 4.6).

Measured (quick: one training set of 20 and of 40 demonstrations, 40 MDN steps, 16 held-out
tasks), seed 0 / 1 / 2: the straight line (zero shape weights) solves 0.25 / 0.44 / 0.06 of
the tasks, one of the K component means of each MDN 0.62-0.75 / 0.88 / 0.50, the nearest
demonstration 0.62 and 0.56 / 0.50 / 0.38. After 40 steps the MDNs' most probable mode (0.19
for seed 0) is no better than the straight line: the mixing coefficients are not trained yet,
so the quick test checks the component means, not the mode choice. The failure cost is first
evaluated after ``failure_every`` = 100 steps, so at this size it never acts.
"""

from __future__ import annotations

import json
from dataclasses import replace
from pathlib import Path

import matplotlib.image

from app.experiments.random_obstacles import FULL_MDN, MIXTURES, NEAREST, QUICK, run
from app.experiments.report import run_experiment
from vmp.generalize.mdn import MDN


def test_the_mdn_modes_solve_more_tasks_than_the_straight_line(tmp_path: Path) -> None:
    report = run_experiment("random-obstacles", 0, tmp_path, True)
    data = json.loads((tmp_path / "results.json").read_text())["data"]
    assert data["demonstrator"]["demo_weights_success"] == 1.0  # every demonstration is a solution
    straight = data["straight_line_success"]
    assert QUICK.n_steps < MDN().failure_every
    assert set(data["success"]) == {str(size) for size in QUICK.sizes}
    for size, success in data["success"].items():
        solved = data["solved_by_one_of_the_modes"][size]
        for name in MIXTURES:
            # the most probable mean is one of the K means: "one of the modes" bounds the mode's rate
            assert solved[name][0] >= success[name][0], (size, name)
            assert solved[name][0] > straight + 0.25, (size, name)
        assert success[NEAREST][0] > straight + 0.25, size
        # fewer steps than failure_every: the failure cost never acts, the fits are the same
        assert success[FULL_MDN] == success["MDN NLL+entropy"], size
    assert matplotlib.image.imread(tmp_path / "plot.png").ndim == 3
    assert report.figure is not None and len(report.figure.axes) == len(QUICK.sizes) + 8


def test_the_result_does_not_depend_on_the_number_of_worker_processes(tmp_path: Path) -> None:
    small = replace(QUICK, sizes=(20,), n_steps=20)
    alone = run(0, tmp_path, True, settings=small)
    spread = run(0, tmp_path, True, settings=replace(small, workers=2))
    assert alone.data["success"] == spread.data["success"]
