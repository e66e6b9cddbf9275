"""Background jobs with progress you can poll: generalizer training and experiments."""

from __future__ import annotations

import itertools
import logging
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

from app.errors import NotFoundError

logger = logging.getLogger(__name__)

#: A job's work: called with a ``progress(fraction)`` callback, returns a JSON-ready result.
Work = Callable[[Callable[[float], None]], Any]


@dataclass
class Job:
    """One background job.

    Attributes:
        id: Job id.
        kind: What it does, e.g. "train" or "experiment".
        name: What it works on, e.g. a generalizer's or an experiment's name.
        status: "running", "done" or "failed".
        progress: Fraction done in [0, 1].
        result: The work's return value once done.
        error: The failure's message once failed.
    """

    id: int
    kind: str
    name: str
    status: str = "running"
    progress: float = 0.0
    result: Any = None
    error: str | None = None
    started: float = field(default_factory=time.time)
    finished: float | None = None

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready view."""
        return {
            "id": self.id,
            "kind": self.kind,
            "name": self.name,
            "status": self.status,
            "progress": self.progress,
            "result": self.result,
            "error": self.error,
            "started": self.started,
            "finished": self.finished,
        }


class Jobs:
    """Runs jobs in daemon threads and keeps their status (in memory, for this process)."""

    def __init__(self) -> None:
        self._jobs: dict[int, Job] = {}
        self._ids = itertools.count(1)
        self._lock = threading.Lock()
        self._threads: list[threading.Thread] = []

    def start(self, kind: str, name: str, work: Work, on_end: Callable[[Job], None] | None = None) -> Job:
        """Start ``work`` in a thread; ``on_end(job)`` runs in that thread when it ends."""
        with self._lock:
            job = Job(next(self._ids), kind, name)
            self._jobs[job.id] = job

        def report(fraction: float) -> None:
            job.progress = min(1.0, max(0.0, float(fraction)))

        def run() -> None:
            try:
                job.result = work(report)
                job.progress, job.status = 1.0, "done"
            except Exception as error:  # reported through the job's status
                logger.exception("%s job %r failed", kind, name)
                job.status, job.error = "failed", f"{type(error).__name__}: {error}"
            job.finished = time.time()
            if on_end is not None:
                on_end(job)

        thread = threading.Thread(target=run, name=f"job-{job.id}-{kind}", daemon=True)
        self._threads.append(thread)
        thread.start()
        return job

    def get(self, job_id: int) -> Job:
        """The job ``job_id``; NotFoundError if there is none."""
        with self._lock:
            if job_id not in self._jobs:
                raise NotFoundError(f"no job with id {job_id}")
            return self._jobs[job_id]

    def all(self) -> list[Job]:
        """Every job of this process, oldest first."""
        with self._lock:
            return list(self._jobs.values())

    def join(self, timeout: float = 10.0) -> None:
        """Wait for running jobs to end (at shutdown)."""
        for thread in self._threads:
            thread.join(timeout)
