"""Quick run of RL on top of SL on hit-ball (sec. 6.2.2): every cost a MuJoCo rollout.

Quick size: hit-ball's quick demonstrations (10) and 4 test targets, 2 failed targets improved
with 3 updates of 4 rollouts per method. What the test holds: the improved targets are ones the
mode failed; the best stop so far never gets worse than the mode's and at least one method
improves on it; the rollouts each method reports are the ones its searches made, and the run's
total is the number of rollouts actually made (the progress bar counts every rollout
``rollout_many`` finishes); the same seed gives the same results with 1 and 2 workers.
Measured, seed 0: mode stop distances 0.81 / 0.28 m, best after 12 rollouts CMA-ES 0.50 / 0.16,
PI^BB 0.33 / 0.15, MDN samples 0.77 / 0.19 m; both runs took 69 s on 2 cores shared with other jobs.
"""

from __future__ import annotations

import json
from dataclasses import replace
from pathlib import Path

import numpy as np

from app.experiments import hit_ball, improve
from app.experiments.report import write

KEYS = {
    "settings",
    "targets",
    "rollouts_axis",
    "curves",
    "best_distance",
    "final_mean_distance",
    "rollouts_spent",
    "history",
    "rollouts_total",
    "feedback",
}


def _run(tmp_path: Path, workers: int) -> tuple[dict, list[float]]:
    settings = replace(improve.QUICK, hit_ball=replace(hit_ball.QUICK, workers=workers))
    fractions: list[float] = []
    report = improve.run(0, tmp_path, True, fractions.append, settings=settings)
    out = tmp_path / f"workers-{workers}"
    write(report, out)
    return json.loads((out / "results.json").read_text()), fractions


def test_improvement_never_worsens_the_mode_counts_its_rollouts_and_ignores_workers(tmp_path: Path) -> None:
    results, fractions = _run(tmp_path, 1)
    data, settings = results["data"], improve.QUICK
    assert set(data) == KEYS and (tmp_path / "workers-1" / "plot.png").is_file()
    start = np.asarray(data["targets"]["mode_distance"])
    assert len(start) == settings.n_targets and np.all(start >= hit_ball.RADIUS)
    improved = []
    for name in improve.METHODS:
        best = np.asarray(data["best_distance"][name])
        assert np.all(best <= start)
        improved.append(bool(np.any(best < start)))
        curve = data["curves"][name]["median_distance"]
        assert curve[0] == np.median(start) and curve == sorted(curve, reverse=True)
        assert data["rollouts_spent"][name] == [settings.budget] * settings.n_targets
    assert any(improved[:2]), "neither CMA-ES nor PI^BB got nearer than the mode"
    for name in improve.SEARCHES:
        for history in data["history"][name]:
            assert [u["rollouts"] for u in history] == data["rollouts_axis"][1:]
            np.testing.assert_allclose(history[-1]["best_cost"], min(u["best_cost"] for u in history))
        searched = [history[-1]["best_cost"] for history in data["history"][name]]
        assert data["best_distance"][name] == np.minimum(start, searched).tolist()
    # every rollout made advanced the bar by one: the total it reached is the run's accounting
    assert fractions[-1] == 1.0 and max(fractions) == 1.0
    options = settings.hit_ball
    made = options.n_train + options.n_reference + options.n_test
    made += sum(sum(data["rollouts_spent"][name]) for name in improve.METHODS)
    made += len(improve.SEARCHES) * settings.n_targets + 2 * settings.n_targets * settings.n_near
    made += settings.n_targets
    assert data["rollouts_total"] == made == settings.n_rollouts()
    feedback = data["feedback"]
    assert (
        len(feedback["near_success_before"])
        == len(feedback["near_success_after"])
        == (settings.n_targets * settings.n_near)
    )
    two, _ = _run(tmp_path, 2)
    one_data = {key: value for key, value in data.items() if key != "settings"}
    assert {key: value for key, value in two["data"].items() if key != "settings"} == one_data
    assert results["rows"] == two["rows"]
