"""What batch work costs on a backend: hit-ball rollouts per second and the overhead per task.

The overhead is measured with jobs that do nothing: a batch of 2 gives the fixed start of a
batch (a local pool spawns its processes; Ray submits to workers it keeps), a batch of
``n_jobs`` the wall time each further job adds.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np

from app.batch import Backend
from app.sim.rollout import HitBallSetup, rollout_many


def noop(shared: None, job: int) -> int:
    """A job that does nothing (returns ``job``)."""
    return job


@dataclass(frozen=True)
class Overhead:
    """Costs of a batch of no-op jobs.

    Attributes:
        start: Wall time in [s] of a batch of 2 jobs.
        per_task: Wall time in [s] each further job adds.
    """

    start: float
    per_task: float


def _wall(backend: Backend, workers: int, n_jobs: int) -> float:
    started = time.perf_counter()
    backend.map(noop, None, list(range(n_jobs)), workers)
    return time.perf_counter() - started


def task_overhead(backend: Backend, workers: int, n_jobs: int) -> Overhead:
    """The start of a batch and the wall time per job of ``n_jobs`` (> 2) no-op jobs."""
    if n_jobs <= 2:
        raise ValueError(f"the overhead needs n_jobs > 2, got {n_jobs}")
    small, big = _wall(backend, workers, 2), _wall(backend, workers, n_jobs)
    return Overhead(small, (big - small) / (n_jobs - 2))


def rollout_seconds(backend: Backend, weights: np.ndarray, setup: HitBallSetup, workers: int) -> float:
    """Wall time in [s] of one ``rollout_many`` batch of (m, 20) ``weights`` on ``backend``."""
    started = time.perf_counter()
    rollout_many(weights, setup, workers, backend=backend)
    return time.perf_counter() - started
