"""Independent jobs of an experiment spread over worker processes, behind one progress bar.

Each worker receives the data every job shares once, at its start, and then computes
``function(shared, job)`` for the jobs it is handed; the results come back in job order, so a
run does not depend on the number of workers.
"""

from __future__ import annotations

import multiprocessing
import os
from collections.abc import Callable, Sequence
from typing import Any, TypeVar

import torch

from app.experiments.report import ProgressCallback, progress_bar

Job = TypeVar("Job")
Result = TypeVar("Result")

_SHARED: Any = None
_FUNCTION: Callable[[Any, Any], Any] | None = None


def _init_worker(function: Callable[[Any, Any], Any], shared: Any) -> None:
    global _FUNCTION, _SHARED
    _FUNCTION, _SHARED = function, shared
    torch.set_num_threads(1)  # small networks: one thread per process is fastest


def _call(job: Any) -> Any:
    assert _FUNCTION is not None, "worker not initialised"
    return _FUNCTION(_SHARED, job)


def map_jobs(
    function: Callable[[Any, Job], Result],
    shared: Any,
    jobs: Sequence[Job],
    workers: int,
    description: str,
    progress: ProgressCallback | None = None,
) -> list[Result]:
    """``[function(shared, job) for job in jobs]``, in ``workers`` processes, with a progress bar.

    Args:
        function: A module-level function (it is sent to spawned processes by name).
        shared: Data every job needs (pickled once per worker).
        jobs: The jobs, each pickled to a worker.
        workers: Processes; 0 = one per CPU, 1 = in this process (torch set to one thread).
        description: The progress bar's label.
        progress: Also told the fraction of jobs done; what it raises stops the jobs.
    """
    count = workers or os.cpu_count() or 1
    results: list[Result] = []
    with progress_bar(description, len(jobs), progress) as advance:
        if count == 1 or len(jobs) <= 1:
            threads = torch.get_num_threads()
            _init_worker(function, shared)
            try:
                for job in jobs:
                    results.append(function(shared, job))
                    advance()
            finally:
                torch.set_num_threads(threads)
            return results
        context = multiprocessing.get_context("spawn")
        with context.Pool(min(count, len(jobs)), _init_worker, (function, shared)) as pool:
            for result in pool.imap(_call, jobs):
                results.append(result)
                advance()
    return results
