"""Quick run of the discriminator experiment (sec. 6.2.2): its rows are what they say.

At the quick size (one training set of 20 and of 40 demonstrations, 40 MDN steps, 60 labelled
tasks) the discriminator is too small to be measured here; the figures of its gain come from the
full run (docs/results). What the test holds: the MDN's most probable mode is random-obstacles'
own row for the same training set, the best-of-K bound bounds every way of choosing among the K
modes, and the run is deterministic.
"""

from __future__ import annotations

import json
from pathlib import Path

import matplotlib.image

from app.experiments.discriminator import BEST_OF_K, METHODS, MODE, QUICK, RANKED_MODES
from app.experiments.random_obstacles import FULL_MDN
from app.experiments.report import run_experiment


def test_the_rows_match_random_obstacles_and_the_bound_holds(tmp_path: Path) -> None:
    run_experiment("discriminator", 0, tmp_path / "discriminator", True)
    run_experiment("random-obstacles", 0, tmp_path / "random-obstacles", True)
    data = json.loads((tmp_path / "discriminator" / "results.json").read_text())["data"]
    obstacles = json.loads((tmp_path / "random-obstacles" / "results.json").read_text())["data"]
    assert set(data["success"]) == {str(size) for size in QUICK.obstacles.sizes}
    for size, success in data["success"].items():
        assert set(success) == set(METHODS)
        # the same pool, test tasks, training set and model seed as random-obstacles' full MDN
        assert success[MODE] == obstacles["success"][size][FULL_MDN]
        assert success[BEST_OF_K] == obstacles["solved_by_one_of_the_modes"][size][FULL_MDN]
        # a choice among the K means can never beat a perfect one
        assert success[RANKED_MODES][0] <= success[BEST_OF_K][0]
        assert all(0.0 < share < 1.0 for share in data["labelled_candidates_success"][size])
    assert matplotlib.image.imread(tmp_path / "discriminator" / "plot.png").ndim == 3


def test_the_same_seed_gives_the_same_results(tmp_path: Path) -> None:
    first = run_experiment("discriminator", 1, tmp_path / "a", True)
    second = run_experiment("discriminator", 1, tmp_path / "b", True)
    assert [row.ours for row in first.rows] == [row.ours for row in second.rows]
