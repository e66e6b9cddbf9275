"""A local via-point planner on random obstacles (thesis sec. 6.2.1, future work).

Instead of learning where a motion must go from demonstrations of many tasks (the MDN of
``random-obstacles``), take one VMP fitted on a training set's demonstrations, set the task's
start and goal, and let :func:`vmp.planner.place_via_points` put via-points where its mean comes
within ``margin`` of a disc. The same pool, test tasks and training sets as ``random-obstacles``
(so its MDN rows are the comparison); the planner sees the discs, which the MDN learns from
data, so the two answer different questions: what the geometry alone buys, and how many
via-points it costs. Scored like ``random-obstacles``: the evaluator's discs (radius 2) and the
demonstrations' clearance (radius 3); beside it the same VMP without the planner. Then, in
MuJoCo, the humanoid's reach around an obstacle put where no demonstration went
(:mod:`app.experiments.planner_reach`), played as demonstrated and as planned.

The VMP has the minimum-jerk elementary trajectory (the studio's default), so the via-points
bend the motion without a corner in its velocity; with the line elementary trajectory of
``random-obstacles`` the paths have corners at the via-points (0.98 instead of 0.965 of one
set's test tasks, measured on seed 0's first set of 100).
"""

from __future__ import annotations

import copy
from dataclasses import asdict, dataclass
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

from app.experiments import planner_reach, random_obstacles
from app.experiments.parallel import map_jobs
from app.experiments.report import ProgressCallback, Report
from vmp import VMP
from vmp.datasets.obstacles import ObstacleWorld
from vmp.planner import Spheres, place_via_points

PLANNED = "one demonstrated VMP + planner"
UNPLANNED = "one demonstrated VMP (its mean)"
METHODS = (PLANNED, UNPLANNED)
THESIS = random_obstacles.THESIS[random_obstacles.FULL_MDN]


@dataclass(frozen=True)
class Settings:
    """Sizes of one run.

    Attributes:
        obstacles: The random-obstacles run whose pool, test tasks and training sets are used.
        margin: Distance the planner keeps from the discs of the evaluator's radius.
        max_via_points: Most via-points per task.
        reach_margin: Distance [m] the MuJoCo reach keeps from its unseen obstacle
            (:mod:`app.experiments.planner_reach`).
    """

    obstacles: random_obstacles.Settings = random_obstacles.FULL
    margin: float = 0.5
    max_via_points: int = 6
    reach_margin: float = 0.06


FULL = Settings()
QUICK = Settings(random_obstacles.QUICK)


@dataclass(frozen=True)
class _SetResult:
    size: int
    index: int
    success: dict[str, float]  # method -> share of test tasks solved (evaluator's discs)
    strict_success: dict[str, float]  # method -> the same against the demonstrations' discs
    clear: float  # share of test tasks on which the planner reached its margin
    via_points: list[int]  # per test task, via-points placed
    example: list[PlannedTask]  # the first test tasks


@dataclass(frozen=True)
class PlannedTask:
    """One task's paths, (n_points, 2) each, before and after planning, and what the planner did."""

    unplanned: np.ndarray
    planned: np.ndarray
    via_points: int
    clear: bool


def plan_task(vmp: VMP, query: np.ndarray, world: ObstacleWorld, settings: Settings) -> PlannedTask:
    """Set the task's start and goal on a copy of ``vmp`` and plan round its discs."""
    centres, starts, goals = world.split(query[None])
    task_vmp = copy.deepcopy(vmp)  # shares the caches the task's start and goal leave unchanged
    task_vmp.set_start(starts[0])
    task_vmp.set_goal(goals[0])
    x = np.linspace(1.0, 0.0, world.n_points)
    unplanned = task_vmp.mean(x)
    discs = Spheres(centres[0], np.full(world.n_obstacles, world.radius))
    plan = place_via_points(task_vmp, discs, settings.margin, settings.max_via_points)
    return PlannedTask(unplanned, task_vmp.mean(x), len(plan.via_points), plan.clear)


def _solved(task: random_obstacles.ObstacleTask, paths: np.ndarray, world: ObstacleWorld) -> float:
    inside = np.abs(paths).max(axis=(1, 2)) <= world.workspace
    return float((inside & ~world.collides(task.scored_q, paths)).mean())


def _score_set(
    shared: tuple[Settings, random_obstacles.ObstacleTask, list[tuple[np.ndarray, np.ndarray]]],
    job: tuple[int, int, np.ndarray, int],
) -> _SetResult:
    """Fit one VMP on a training set's demonstrations, plan every test task, score."""
    settings, task, demos = shared
    size, index, rows, _ = job
    world, strict = task.check.world, task.strict_check.world
    vmp = VMP(2, n_kernels=settings.obstacles.n_kernels).fit([demos[i] for i in rows])
    planned = [plan_task(vmp, q, world, settings) for q in task.scored_q]
    paths = np.stack([p.planned for p in planned])
    unplanned = np.stack([p.unplanned for p in planned])
    success = {PLANNED: _solved(task, paths, world), UNPLANNED: _solved(task, unplanned, world)}
    strict_success = {PLANNED: _solved(task, paths, strict), UNPLANNED: _solved(task, unplanned, strict)}
    return _SetResult(
        size,
        index,
        success,
        strict_success,
        float(np.mean([p.clear for p in planned])),
        [p.via_points for p in planned],
        planned[:4],
    )


def run(
    seed: int,
    out: Path,
    quick: bool,
    progress: ProgressCallback | None = None,
    settings: Settings | None = None,
) -> Report:
    """Run the planner on random obstacles' test tasks; ``out`` is where the caller writes the results."""
    settings = settings or (QUICK if quick else FULL)
    task, demos, _, rng = random_obstacles.prepare(settings.obstacles, seed, "test")
    jobs = random_obstacles.training_sets(settings.obstacles, rng)
    results = map_jobs(
        _score_set,
        (settings, task, demos.as_demos()),
        jobs,
        settings.obstacles.workers,
        "planner (training sets)",
        progress,
    )
    sizes = settings.obstacles.sizes
    strict_radius = task.strict_check.world.radius
    report = Report("planner", seed, quick)
    for size in sizes:
        mine = [r for r in results if r.size == size]
        for name in METHODS:
            values = np.array([r.success[name] for r in mine])
            note = f"+- {values.std():.3f} over {len(values)} sets"
            report.add(f"{name}, {size} demos", "success rate", values.mean(), None, note)
            report.add(
                f"{name}, {size} demos",
                f"success rate, discs of radius {strict_radius:g}",
                float(np.mean([r.strict_success[name] for r in mine])),
            )
        counts = np.concatenate([r.via_points for r in mine])
        report.add(
            f"{PLANNED}, {size} demos",
            "share of tasks planned clear of the margin",
            np.mean([r.clear for r in mine]),
        )
        report.add(
            f"{PLANNED}, {size} demos",
            "via-points placed per task (mean)",
            counts.mean(),
            None,
            f"max {counts.max()}",
        )
    reach = planner_reach.reach_around(seed, settings.reach_margin)
    for name, outcome in reach.items():
        row = f"MuJoCo reach round an unseen obstacle, {name}"
        report.add(row, "control ticks in contact with the obstacle", float(outcome.contact_ticks))
        report.add(row, "hand's closest approach to the obstacle (m)", outcome.clearance)
        report.add(row, "hand's distance from the goal at the end (m)", outcome.goal_error)
        report.add(row, "via-points placed", float(outcome.via_points))
    report.data = {
        "mujoco_reach": {name: asdict(outcome) for name, outcome in reach.items()},
        "settings": asdict(settings),
        "success": {
            str(s): {n: [r.success[n] for r in results if r.size == s] for n in METHODS} for s in sizes
        },
        "success_strict_radius": {
            str(s): {n: [r.strict_success[n] for r in results if r.size == s] for n in METHODS} for s in sizes
        },
        "via_points": {
            str(s): np.bincount(np.concatenate([r.via_points for r in results if r.size == s])).tolist()
            for s in sizes
        },
    }
    report.notes = [
        f"The same pool, test tasks and training sets as random-obstacles seed {seed}: compare with its full MDN "
        f"(the thesis's {', '.join(f'{v:.2f} with {k}' for k, v in THESIS.items())} demonstrations). The planner "
        f"knows the discs; the MDN learns them from data. Margin {settings.margin:g}, at most "
        f"{settings.max_via_points} via-points per task.",
    ]
    report.figure = _figure(task, results[-1], task.check.world)
    return report


def _figure(task: random_obstacles.ObstacleTask, last: _SetResult, world: ObstacleWorld) -> plt.Figure:
    """Planned paths of the first test tasks of the last training set."""
    figure, axes = plt.subplots(1, len(last.example), figsize=(4 * len(last.example), 4.2), squeeze=False)
    centres, starts, goals = world.split(task.scored_q[: len(last.example)])
    for k, (axis, example) in enumerate(zip(axes[0], last.example, strict=True)):
        for centre in centres[k]:
            axis.add_patch(plt.Circle(tuple(centre), world.radius, color="grey", alpha=0.5))
        axis.plot(*example.unplanned.T, color="tab:blue", ls="--", lw=1, label="demonstrated VMP")
        axis.plot(*example.planned.T, color="tab:red", lw=1.5, label="with the planner's via-points")
        axis.plot(*starts[k], "ko", ms=4)
        axis.plot(*goals[k], "k*", ms=7)
        axis.set(
            xlim=(-world.workspace, world.workspace),
            ylim=(-world.workspace, world.workspace),
            aspect="equal",
            title=f"{example.via_points} via-point{'s' * (example.via_points != 1)}",
        )
    axes[0, 0].legend(fontsize=7, loc="lower right")
    figure.suptitle(f"planner, {last.size} demonstrations: one VMP, via-points placed round the discs")
    figure.tight_layout()
    return figure
