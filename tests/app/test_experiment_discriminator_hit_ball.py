"""Quick run of the discriminator on hit-ball (sec. 6.2.2): every check a rollout, its rows bounded.

At the quick size (10 demonstrations, 4 test and 6 labelled targets) nothing is measured; the
full run is on the results page. What the test holds: no pick among the K means beats a perfect
one, every sample count has its row, and the mode row is hit-ball's own MDN mode row.
"""

from __future__ import annotations

import json
from pathlib import Path

from app.experiments import hit_ball
from app.experiments.discriminator_hit_ball import BOUND, LABELLED, MODE, QUICK
from app.experiments.report import run_experiment


def test_the_picks_are_bounded_and_the_mode_is_hit_balls(tmp_path: Path) -> None:
    run_experiment("discriminator-hit-ball", 0, tmp_path / "discriminator", True)
    success = json.loads((tmp_path / "discriminator" / "results.json").read_text())["data"]["success"]
    assert success[MODE] <= success[BOUND] and success["top-ranked of the K modes"] <= success[BOUND]
    assert {f"top-ranked of {s} sample{'s' * (s > 1)}" for s in QUICK.sample_counts} < set(success)
    assert 0.0 <= success[LABELLED] <= 1.0
    run_experiment("hit-ball", 0, tmp_path / "hit-ball", True)
    modes = json.loads((tmp_path / "hit-ball" / "results.json").read_text())["data"]["success_mode"]
    assert success[MODE] == sum(modes[hit_ball.MDN_NAME]) / len(modes[hit_ball.MDN_NAME])
