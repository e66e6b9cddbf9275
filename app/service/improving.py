"""Improve a generalizer's skill by reinforcement learning in its task (thesis sec. 6.2.2, RL on top of SL).

"Improve" runs a black-box search (:mod:`vmp.improve`: CMA-ES or PI^BB) over the skill's VMP
weights at one task parameter, as a background job. It starts either at one of the generalizer's
modes there, N(mean, :data:`~vmp.improve.START_SPREAD` x the component's variance) as in the
improve experiment (:mod:`app.experiments.improve`), or at the skill's own weight distribution
(its mean and the diagonal of its covariance).
Each update rolls out ``batch_size`` weight vectors in the task's simulation (worker processes);
the cost of one is its outcome's distance from the task parameter in [m] (hit-ball: where the
ball stopped). After the start's rollout (update 0) and every update the event "improve" carries
the learning curve's new point.

The start's mean is rolled out first: the curve's point at 0 rollouts, not counted in the
budget (as in the experiment). A robot keeps the best motion it has seen, so each point's best
cost is the lowest so far, the start's included. The skill's own weights are rolled out too
(unless they are the start): Improve never makes the skill worse at the task parameter.

Ending: a *stop* (:meth:`Improvements.stop`) ends the search after the update under way and
stores the best weights rolled out so far, as a run that ends by itself does; a *cancel* of the
job (:meth:`app.jobs.Jobs.cancel`) ends it at the next rollout and stores nothing. Storing makes
the best weights the skill's weight mean as one undoable revision
(:meth:`~app.service.skills.Skills.set_weights`; via-points kept), if they beat the skill's own
weights; otherwise nothing is stored (no new revision).
"""

from __future__ import annotations

import threading
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from app.errors import ConflictError
from app.jobs import Jobs, JobView, Report
from app.service.events import Events
from app.service.skills import Skills
from app.sim.success import SuccessCheck
from vmp._validate import choice, count
from vmp.exceptions import ConfigError
from vmp.generalize.base import Mixture
from vmp.improve import METHODS, START_SPREAD, Search, Update, improve_all
from vmp.vmp import VMP

#: Where a search starts: a mode of the generalizer at the query, or the skill's weights.
STARTS = ("mode", "skill")
#: Bounds of the updates of one run and of the rollouts per update.
UPDATES, BATCH = (1, 200), (2, 32)


def check_request(method: str, start: str, n_updates: int, batch_size: int, seed: int) -> None:
    """Raises ConfigError naming the first bad value and what is allowed."""
    choice("method", method, tuple(sorted(METHODS)))
    choice("start", start, STARTS)
    count("n_updates", n_updates, *UPDATES)
    count("batch_size", batch_size, *BATCH)
    count("seed", seed, 0)


def mode_start(mixture: Mixture, mode: int, scale: float) -> tuple[np.ndarray, np.ndarray]:
    """The start distribution at mode ``mode`` (0: the most probable) of a one-query mixture.

    Args:
        mixture: The generalizer's prediction at one query, in model units (skill weights x ``scale``).
        mode: Index of the component by mixing weight, largest first.
        scale: The generalizer's weight scale.

    Returns:
        (D,) mean and (D, D) covariance START_SPREAD x diag(variance), in skill weight units.

    Raises:
        ConfigError: ``mode`` is not an index of a component.
    """
    order = np.argsort(-mixture.weights[0], kind="stable")
    if not _integer(mode) or not 0 <= mode < len(order):
        raise ConfigError(
            f"mode must be an integer in [0, {len(order) - 1}] (the generalizer has {len(order)} "
            f"modes here), got {mode!r}"
        )
    k = order[mode]
    return mixture.means[0, k] / scale, np.diag(START_SPREAD * mixture.variances[0, k]) / scale**2


def skill_start(skill: VMP) -> tuple[np.ndarray, np.ndarray]:
    """The start distribution at a position skill's own weights: (D,) its weight mean and (D, D)
    the diagonal of its weight covariance (demonstrations of a low-dimensional family, such as the
    hit-ball paths, give a singular full one)."""
    return skill.weight_mean, np.diag(np.diag(skill.weight_cov))


@dataclass(frozen=True)
class Plan:
    """One improvement to run.

    Attributes:
        generalizer_id: Whose task and skill. skill_id: The skill whose weights change.
        query: (n_parameters,) the task parameter.
        method: The search's name ("cmaes", "pibb"). search: It, at its start distribution, in
            skill weight units.
        n_updates: Largest number of updates.
        workers: Processes that roll out each batch.
        start: What it started from, one of :data:`STARTS`. mode: The start mode's index (by
            mixing weight) for a "mode" start, else None.
    """

    generalizer_id: int
    skill_id: int
    query: np.ndarray
    method: str
    search: Search
    n_updates: int
    workers: int
    start: str
    mode: int | None


@dataclass
class _Run:
    """A running improvement: its job, once known, and its stop request."""

    skill_id: int
    job_id: int = 0
    known: threading.Event = field(default_factory=threading.Event)
    stop: threading.Event = field(default_factory=threading.Event)


class Improvements:
    """The improvements running, at most one per generalizer and per skill; thread-safe.

    Args:
        jobs: Runs them. events: Where each update is published ("improve").
        skills: Where the best weights are stored.
    """

    def __init__(self, jobs: Jobs, events: Events, skills: Skills) -> None:
        self._jobs, self._events, self._skills = jobs, events, skills
        self._running: dict[int, _Run] = {}  # by generalizer id
        self._lock = threading.Lock()

    def start(self, plan: Plan, check: SuccessCheck) -> JobView:
        """Start ``plan`` with the task's ``check`` as a job; returns the job.

        Its result: ``curve`` (the start, then per update: ``rollouts``, ``best_cost`` and
        ``mean_cost`` in [m]), ``start_cost``, ``skill_cost`` (of the skill's weights before),
        ``best_cost``, ``best_weights``, ``success`` (best
        within the task's ``radius``), ``stored`` (whether the skill got them), ``stopped`` (a stop
        ended it early), ``rollouts`` (the search's), ``revision`` (the skill's, after) and what
        was run (``method``, ``start``, ``mode``, ``query``).

        Raises:
            ConflictError: The generalizer or the skill is being improved already.
        """
        gid = plan.generalizer_id
        with self._lock:
            if gid in self._running:
                raise ConflictError(
                    f"generalizer {gid} is improving its skill already (job {self._running[gid].job_id}); "
                    "stop it first"
                )
            other = next((g for g, run in self._running.items() if run.skill_id == plan.skill_id), None)
            if other is not None:
                raise ConflictError(
                    f"skill {plan.skill_id} is being improved already through generalizer {other}; stop it first"
                )
            run = self._running[gid] = _Run(plan.skill_id)
        try:
            job = self._jobs.start(
                "improve",
                f"generalizer {gid}",
                lambda report: self._work(plan, check, run, report),
                on_end=lambda _: self._ended(gid),
            )
        except BaseException:
            self._ended(gid)
            raise
        run.job_id = job.id
        run.known.set()
        return job

    def stop(self, generalizer_id: int) -> JobView:
        """Ask the generalizer's running improvement to stop after its update under way, keeping
        the best weights found; returns its job.

        Raises:
            ConflictError: None runs.
        """
        with self._lock:
            run = self._running.get(generalizer_id)
        if run is None:
            raise ConflictError(f"generalizer {generalizer_id} is not improving its skill; nothing to stop")
        run.known.wait()
        run.stop.set()
        return self._jobs.get(run.job_id)

    def _ended(self, generalizer_id: int) -> None:
        with self._lock:
            self._running.pop(generalizer_id, None)

    def _work(self, plan: Plan, check: SuccessCheck, run: _Run, report: Report) -> dict[str, Any]:
        run.known.wait()
        batch_size = plan.search.batch_size
        targets = np.tile(plan.query, (batch_size, 1))  # (B, n_parameters)
        start = plan.search.mean  # (D,) not yet moved
        own = [] if plan.start == "skill" else [self._skills.position_vmp(plan.skill_id).weight_mean]
        total, done = 1 + len(own) + plan.n_updates * batch_size, [0]
        curve: list[dict[str, float]] = []

        def advance(count: int) -> None:  # raises JobCancelled once the job's cancel was asked
            done[0] += count
            report(done[0] / total)

        def add(update: int, rollouts: int, best: float, mean: float) -> None:
            point = {"rollouts": rollouts, "best_cost": best, "mean_cost": mean}
            curve.append(point)
            payload = {"job_id": run.job_id, "generalizer_id": plan.generalizer_id, "update": update}
            self._events.publish("improve", {**payload, **point})

        first = np.stack([start, *own])  # the start, and the skill's weights unless they are the start
        start_cost, skill_cost = (
            float(c) for c in check.distances(first, targets[: len(first)], 1, advance)[[0, -1]]
        )
        add(0, 0, start_cost, start_cost)

        def evaluate(batch: np.ndarray) -> np.ndarray:  # (1, B, D) weights -> (1, B) costs [m]
            return check.distances(batch[0], targets, plan.workers, advance)[None]

        def updated(index: int, updates: list[Update]) -> bool:
            (update,) = updates
            add(index + 1, update.rollouts, min(start_cost, update.best_cost), update.mean_cost)
            return run.stop.is_set()

        (found,) = improve_all([plan.search], evaluate, plan.n_updates, updated)
        searched = found.best_cost < start_cost
        best, best_cost = (found.best_weights, found.best_cost) if searched else (start, start_cost)
        stored = best_cost < skill_cost
        revision = (
            self._skills.set_weights(plan.skill_id, best) if stored else self._skills.get(plan.skill_id)
        ).revision
        return {
            "curve": curve,
            "start_cost": start_cost,
            "skill_cost": skill_cost,
            "best_cost": best_cost,
            "best_weights": best.tolist(),
            "success": bool(best_cost <= check.radius),
            "radius": check.radius,
            "stored": stored,
            "stopped": len(curve) <= plan.n_updates,
            "rollouts": found.rollouts,
            "revision": revision,
            "skill_id": plan.skill_id,
            "method": plan.method,
            "start": plan.start,
            "mode": plan.mode,
            "query": plan.query.tolist(),
        }


def _integer(value: object) -> bool:
    return isinstance(value, (int, np.integer)) and not isinstance(value, bool)
