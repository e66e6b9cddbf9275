"""Quick run of the planner experiment (sec. 6.2.1) on random obstacles' test tasks.

Measured (quick, seed 0): one VMP of 20 / 40 demonstrations solves 0.31 / 0.31 of the 16 test
tasks by its mean and 1.00 / 1.00 with the planner's via-points (1.9 / 1.8 per task).
"""

from __future__ import annotations

import copy
import json
from pathlib import Path

import numpy as np

from app.experiments.planner import PLANNED, QUICK, UNPLANNED, plan_task
from app.experiments.random_obstacles import prepare, training_sets
from app.experiments.report import run_experiment
from vmp import VMP


def test_the_planner_solves_more_tasks_than_the_same_vmp_without_it(tmp_path: Path) -> None:
    run_experiment("planner", 0, tmp_path, True)
    data = json.loads((tmp_path / "results.json").read_text())["data"]
    task, demos, _, rng = prepare(QUICK.obstacles, 0, "test")
    for size, success in data["success"].items():
        assert success[PLANNED][0] >= success[UNPLANNED][0] + 0.5, size
        strict = data["success_strict_radius"][size]
        assert all(strict[name][0] <= success[name][0] for name in success)
        assert sum(data["via_points"][size]) == QUICK.obstacles.n_test
    # the unplanned row, recomputed: each training set's VMP through each task's start and goal
    world = task.check.world
    x = np.linspace(1.0, 0.0, world.n_points)
    for size, _, rows, _ in training_sets(QUICK.obstacles, rng):
        vmp = VMP(2, n_kernels=QUICK.obstacles.n_kernels).fit([demos.as_demos()[i] for i in rows])
        paths = []
        for q in task.scored_q:
            through = copy.deepcopy(vmp)
            through.set_start(q[6:8])
            through.set_goal(q[8:10])
            paths.append(through.mean(x))
        assert (
            data["success"][str(size)][UNPLANNED][0]
            == (~world.collides(task.scored_q, np.stack(paths))).mean()
        )
    # every path the planner calls clear keeps the margin from every disc, at the evaluator's points
    for q in task.scored_q:
        planned = plan_task(vmp, q, world, QUICK)
        if planned.clear:
            assert world.gaps(q[None], planned.planned[None])[0] >= QUICK.margin - 1e-9
    # in MuJoCo: as demonstrated the hand runs into the unseen obstacle; planned, it goes round
    reach = data["mujoco_reach"]
    assert reach["demonstrated"]["contact_ticks"] > 0 and reach["demonstrated"]["clearance"] < 0.0
    assert reach["demonstrated"]["goal_error"] > 0.05  # held up by the obstacle
    planned_reach = reach["planned"]
    assert planned_reach["contact_ticks"] == 0 and planned_reach["via_points"] >= 1
    assert planned_reach["clearance"] >= QUICK.reach_margin and planned_reach["goal_error"] < 0.005
