"""Quick run of the failure-cost ablation on random obstacles.

At quick size (40 MDN steps) the failure cost, first evaluated after ``failure_every`` = 100
steps, never acts, so every variant must reproduce the model trained without it: this checks
that the variants are compared on the same training sets from the same initialisation. What the
forms change is measured only at full size (seed 0, quick: every variant 0.19 mode success,
0.69 solved by one of the K modes).
"""

from __future__ import annotations

import json
from pathlib import Path

import matplotlib.image

from app.experiments.failure_ablation import QUICK, VARIANTS
from app.experiments.report import run_experiment
from vmp.generalize.mdn import MDN

NONE = "no failure cost (NLL+entropy)"


def test_quick_variants_share_training_sets_and_the_mode_is_bounded_by_the_best_mode(tmp_path: Path) -> None:
    assert QUICK.n_steps < MDN().failure_every  # the premise of this test
    run_experiment("failure-ablation", 0, tmp_path, True)
    data = json.loads((tmp_path / "results.json").read_text())["data"]
    success, solved = data["success"], data["solved_by_one_of_the_modes"]
    assert set(success) == set(solved) == set(VARIANTS)
    for variant in VARIANTS:
        assert len(success[variant]) == QUICK.n_sets
        assert all(0.0 <= mode <= best for mode, best in zip(success[variant], solved[variant], strict=True))
        assert (success[variant], solved[variant]) == (success[NONE], solved[NONE]), variant
    assert matplotlib.image.imread(tmp_path / "plot.png").ndim == 3
