"""Quick run of the failure-cost ablation on random obstacles, on validation tasks.

At quick size (40 MDN steps) the failure cost, first evaluated after ``failure_every`` = 100
steps, never acts, so every variant with the default three obstacle branches must reproduce the model
trained without it: this checks that the variants are compared on the same training sets from
the same initialisation. The run records the tasks it scored: they are the validation split,
none of them a test task of random-obstacles or a pool task. What the forms change is measured
only at larger sizes (seed 0, quick: the separate-branch variants 0.44 mode success on the 16
validation tasks, 0.88 solved by one of the K modes; one shared branch 0.56 and 0.81; the
nearest demonstration 0.50, the straight line 0.38).
"""

from __future__ import annotations

import json
from pathlib import Path

import matplotlib.image
import numpy as np

from app.experiments.failure_ablation import QUICK, SHARED, VARIANTS
from app.experiments.random_obstacles import STRAIGHT, prepare
from app.experiments.report import run_experiment
from vmp.generalize.mdn import MDN

NONE = "no failure cost (NLL+entropy)"


def test_quick_variants_share_training_sets_and_score_validation_tasks_only(tmp_path: Path) -> None:
    assert QUICK.n_steps < MDN().failure_every  # the premise of this test
    run_experiment("failure-ablation", 0, tmp_path, True)
    data = json.loads((tmp_path / "results.json").read_text())["data"]
    success, solved = data["success"], data["solved_by_one_of_the_modes"]
    assert set(success) == set(solved) == set(VARIANTS)
    for variant in VARIANTS:
        assert len(success[variant]) == QUICK.n_sets
        assert all(0.0 <= mode <= best for mode, best in zip(success[variant], solved[variant], strict=True))
        if variant != SHARED:  # another network: not the same fit
            assert (success[variant], solved[variant]) == (success[NONE], solved[NONE]), variant
    # the scored tasks are the validation split: no test task of random-obstacles, no pool task
    scored = np.array(data["scored_tasks"])
    test, _, _, _ = prepare(QUICK, 0, "test")
    validation, _, _, _ = prepare(QUICK, 0, "validation")
    assert data["scored_on"] == "validation" and np.array_equal(scored, validation.scored_q)
    for other in (test.scored_q, test.pool_q):
        assert not (scored[:, None] == other[None]).all(axis=2).any()
    line = np.zeros((len(scored), validation.pool_w.shape[1]))
    assert data["references"][STRAIGHT] == [validation.check(scored, line).mean()] * QUICK.n_sets
    assert matplotlib.image.imread(tmp_path / "plot.png").ndim == 3
