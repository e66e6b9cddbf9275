"""Independent jobs of an experiment as one batch, behind one progress bar.

Each worker receives the data every job shares once (a local pool: at its start; Ray: from the
object store) and computes ``function(shared, job)`` for the jobs it is handed; the results come
back in job order, so a run does not depend on the backend or the number of workers.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import Any, TypeVar

from app.batch import Backend, current
from app.experiments.report import ProgressCallback, progress_bar

Job = TypeVar("Job")
Result = TypeVar("Result")


def map_jobs(
    function: Callable[[Any, Job], Result],
    shared: Any,
    jobs: Sequence[Job],
    workers: int,
    description: str,
    progress: ProgressCallback | None = None,
    backend: Backend | None = None,
) -> list[Result]:
    """``[function(shared, job) for job in jobs]`` on a backend, with a progress bar as jobs finish.

    Args:
        function: A module-level function (workers find it by name).
        shared: Data every job needs (sent once per worker, or stored once on Ray).
        jobs: The jobs, each sent to a worker.
        workers: Local processes; 0 = one per CPU, 1 = in this process. Torch runs on one thread
            in every worker. A Ray cluster uses all its CPUs instead.
        description: The progress bar's label.
        progress: Also told the fraction of jobs done; what it raises stops the jobs.
        backend: Where the jobs run; default :func:`app.batch.current` (the local pool unless
            the command line chose Ray).
    """
    with progress_bar(description, len(jobs), progress) as advance:
        return (backend or current()).map(function, shared, jobs, workers, advance)
