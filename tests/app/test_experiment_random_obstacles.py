"""Quick run of the random-obstacles experiment (fig. 4.6) and its split of the tasks.

Measured (quick: one training set of 20 and of 40 demonstrations, 40 MDN steps, 16 test
tasks), seed 0 / 1 / 2: the straight line (zero shape weights) solves 0.25 / 0.44 / 0.06 of
the test tasks, the nearest demonstration 0.62-0.75 / 0.44-0.69 / 0.25-0.44, one of the K
component means of each MDN 0.69-0.75 / 0.88-0.94 / 0.62-0.69. After 40 steps the MDNs' most
probable mode (0.19-0.56) is often no better than the nearest demonstration: the mixing
coefficients are not trained yet, so the test checks the component means, not the mode choice.
The failure cost is first evaluated after ``failure_every`` = 100 steps, so at this size it
never acts. Against discs of radius 3 (the clearance the demonstrations keep) every rate drops,
e.g. seed 0 the nearest demonstration 0.62 -> 0.19 with 20 demonstrations.
"""

from __future__ import annotations

import json
from dataclasses import replace
from pathlib import Path
from typing import Any

import matplotlib.image
import numpy as np
import pytest

from app.batch import RayCluster
from app.experiments.parallel import map_jobs
from app.experiments.random_obstacles import (
    FULL_MDN,
    MIXTURES,
    NEAREST,
    QUICK,
    STRAIGHT,
    ObstacleTask,
    _score_set,
    _SetResult,
    prepare,
    training_sets,
)
from app.experiments.report import run_experiment
from vmp.generalize.mdn import MDN


def _shared_rows(a: np.ndarray, b: np.ndarray) -> int:
    """Number of rows of a (n, d) that also are rows of b (m, d)."""
    return int((a[:, None] == b[None]).all(axis=2).any(axis=1).sum())


def test_the_mdn_modes_beat_the_straight_line_and_the_references_are_what_they_say(tmp_path: Path) -> None:
    report = run_experiment("random-obstacles", 0, tmp_path, True)
    data = json.loads((tmp_path / "results.json").read_text())["data"]
    assert data["scored_on"] == "test"
    assert data["demonstrator"]["demo_weights_success"] == 1.0  # every demonstration is a solution
    task, _, _, _ = prepare(QUICK, 0, "test")
    straight = data["straight_line_success"]
    assert straight == task.check(task.scored_q, np.zeros((QUICK.n_test, task.pool_w.shape[1]))).mean()
    assert QUICK.n_steps < MDN().failure_every
    assert set(data["success"]) == {str(size) for size in QUICK.sizes}
    for size, success in data["success"].items():
        solved = data["solved_by_one_of_the_modes"][size]
        for name in MIXTURES:
            # the most probable mean is one of the K means: "one of the modes" bounds the mode's rate
            assert solved[name][0] >= success[name][0], (size, name)
            assert solved[name][0] > straight + 0.25, (size, name)
        assert success[STRAIGHT] == [straight]
        # fewer steps than failure_every: the failure cost never acts, the fits are the same
        assert success[FULL_MDN] == success["MDN NLL+entropy"], size
        # a disc grown by the demonstrations' clearance contains the evaluator's: never more successes
        strict = data["success_strict_radius"][size]
        for name, rates in success.items():
            assert all(s <= r for s, r in zip(strict[name], rates, strict=True)), (size, name)
        # the nearest row, recomputed: the weights of the nearest training query in standardised units
        for rows, rate in zip(data["training_sets"][size], success[NEAREST], strict=True):
            train_q, train_w = task.pool_q[rows], task.pool_w[rows]
            mean, scale = train_q.mean(axis=0), train_q.std(axis=0)
            z, z_train = (task.scored_q - mean) / scale, (train_q - mean) / scale
            nearest = np.linalg.norm(z[:, None] - z_train[None], axis=2).argmin(axis=1)
            assert rate == task.check(task.scored_q, train_w[nearest]).mean(), size
    assert matplotlib.image.imread(tmp_path / "plot.png").ndim == 3
    assert report.figure is not None and len(report.figure.axes) == len(QUICK.sizes) + 8


def test_validation_and_test_tasks_are_disjoint_and_every_seed_draws_its_own() -> None:
    drawn = {}
    for seed in (0, 1):
        test, _, _, _ = prepare(QUICK, seed, "test")
        validation, _, _, _ = prepare(QUICK, seed, "validation")
        assert np.array_equal(test.pool_q, validation.pool_q) and np.array_equal(
            test.eval_q, validation.eval_q
        )
        assert len(test.scored_q) == QUICK.n_test and len(validation.scored_q) == QUICK.n_val
        assert _shared_rows(validation.scored_q, test.scored_q) == 0
        assert _shared_rows(validation.scored_q, test.pool_q) == _shared_rows(test.scored_q, test.pool_q) == 0
        drawn[seed] = test, validation
    (test_0, validation_0), (test_1, validation_1) = drawn[0], drawn[1]
    for a, b in (
        (test_0.pool_q, test_1.pool_q),
        (test_0.scored_q, test_1.scored_q),
        (validation_0.scored_q, validation_1.scored_q),
        (test_0.eval_q, test_1.eval_q),
    ):
        assert _shared_rows(a, b) == 0


#: Two training sets of 20 demonstrations: two jobs, so two workers share them.
SMALL = replace(QUICK, sizes=(20,), n_sets=2, n_steps=20)


@pytest.fixture(scope="module")
def small_sets() -> tuple[ObstacleTask, list[Any], list[_SetResult]]:
    """The task, the jobs and the scores of :data:`SMALL`'s training sets, in this process."""
    task, _, _, rng = prepare(SMALL, 0, "test")
    jobs = training_sets(SMALL, rng)
    return task, jobs, map_jobs(_score_set, task, jobs, 1, "training sets here")


def _assert_same(here: list[_SetResult], there: list[_SetResult]) -> None:
    """Every score and example trajectory equal, bit for bit, in the same order."""
    for a, b in zip(here, there, strict=True):
        assert (a.size, a.index, a.success, a.strict_success) == (
            b.size,
            b.index,
            b.success,
            b.strict_success,
        )
        assert a.any_mode == b.any_mode and a.examples.keys() == b.examples.keys()
        assert all(np.array_equal(a.examples[k], b.examples[k]) for k in a.examples)


def test_the_result_does_not_depend_on_the_number_of_worker_processes(
    small_sets: tuple[ObstacleTask, list[Any], list[_SetResult]],
) -> None:
    task, jobs, here = small_sets
    _assert_same(here, map_jobs(_score_set, task, jobs, 2, "training sets in 2 processes"))


def test_the_result_on_ray_is_the_local_one_bit_for_bit(
    small_sets: tuple[ObstacleTask, list[Any], list[_SetResult]], ray_cluster: RayCluster
) -> None:
    task, jobs, here = small_sets
    _assert_same(here, map_jobs(_score_set, task, jobs, 2, "training sets on Ray", backend=ray_cluster))
