"""Background jobs with progress you can poll and cancel: generalizer training and experiments.

Jobs run on a bounded :class:`~concurrent.futures.ThreadPoolExecutor`. A job's work is called
with ``report(fraction)``; once the job's cancellation was asked, ``report`` raises
:class:`JobCancelled`, so work that reports its progress stops at its next report. A queued job
is cancelled at once.
"""

from __future__ import annotations

import itertools
import logging
import threading
import time
from collections.abc import Callable
from concurrent.futures import Future, ThreadPoolExecutor
from concurrent.futures import wait as wait_futures
from dataclasses import dataclass, replace
from typing import Any

from app.errors import ConflictError, NotFoundError

logger = logging.getLogger(__name__)

#: Progress callback handed to a job's work: ``report(fraction)``, fraction in [0, 1].
Report = Callable[[float], None]
#: A job's work: called with ``report``, returns a JSON-ready result.
Work = Callable[[Report], Any]
#: Jobs that run at once; more wait in the queue.
MAX_WORKERS = 2
#: Job statuses; the last three are final.
STATUSES = ("queued", "running", "done", "failed", "cancelled")


class JobCancelled(Exception):
    """Raised by ``report`` inside a job whose cancellation was asked."""


@dataclass(frozen=True)
class JobView:
    """A background job as it is now.

    Attributes:
        kind: What it does, e.g. "train" or "experiment". name: What it works on.
        status: One of :data:`STATUSES`. progress: Fraction done in [0, 1].
        result: The work's JSON-ready result once done. error: The failure's message.
        started, finished: Unix times in [s] (submission and end).
    """

    id: int
    kind: str
    name: str
    status: str
    progress: float
    result: Any
    error: str | None
    started: float
    finished: float | None


class _Job:
    """A job's mutable state (behind the Jobs lock)."""

    def __init__(self, job_id: int, kind: str, name: str) -> None:
        self.id, self.kind, self.name = job_id, kind, name
        self.status, self.progress = "queued", 0.0
        self.result: Any = None
        self.error: str | None = None
        self.started, self.finished = time.time(), None
        self.cancel = threading.Event()
        self.future: Future[None] | None = None

    def view(self) -> JobView:
        return JobView(
            self.id,
            self.kind,
            self.name,
            self.status,
            self.progress,
            self.result,
            self.error,
            self.started,
            self.finished,
        )


class Jobs:
    """Runs jobs on a bounded thread pool and keeps their status (in memory, for this process).

    Args:
        max_workers: Jobs that run at the same time.
    """

    def __init__(self, max_workers: int = MAX_WORKERS) -> None:
        self._jobs: dict[int, _Job] = {}
        self._ids = itertools.count(1)
        self._lock = threading.Lock()
        self._pool = ThreadPoolExecutor(max_workers=max_workers, thread_name_prefix="vmp-job")

    def start(
        self, kind: str, name: str, work: Work, on_end: Callable[[JobView], None] | None = None
    ) -> JobView:
        """Queue ``work``; ``on_end(view)`` runs when it ends (also if cancelled).

        ``on_end`` sees the final status and runs before the job shows as ended, so whoever polls
        the job until it ends also sees what ``on_end`` stored (a generalizer's status).
        """
        with self._lock:
            job = _Job(next(self._ids), kind, name)
            self._jobs[job.id] = job

        def report(fraction: float) -> None:
            if job.cancel.is_set():
                raise JobCancelled(f"job {job.id} was cancelled")
            with self._lock:
                job.progress = min(1.0, max(0.0, float(fraction)))

        def run() -> None:
            with self._lock:
                if not job.cancel.is_set():
                    job.status = "running"
            try:
                report(0.0)  # a job cancelled before it started ends here
                result = work(report)
                status, error = "done", None
            except JobCancelled:
                result, status, error = None, "cancelled", None
            except Exception as failure:  # reported through the job's status
                logger.exception("%s job %r failed", kind, name)
                result, status, error = None, "failed", f"{type(failure).__name__}: {failure}"
            self._end(job, status, result, error, on_end)

        job.future = self._pool.submit(run)
        job.future.add_done_callback(lambda future: self._on_cancelled(job, future, on_end))
        return job.view()

    def get(self, job_id: int) -> JobView:
        """The job ``job_id``; NotFoundError if there is none."""
        with self._lock:
            if job_id not in self._jobs:
                raise NotFoundError(f"no job with id {job_id}")
            return self._jobs[job_id].view()

    def all(self) -> list[JobView]:
        """Every job of this process, oldest first."""
        with self._lock:
            return [job.view() for job in self._jobs.values()]

    def cancel(self, job_id: int) -> JobView:
        """Cancel a job: a queued one at once, a running one at its next progress report.

        Raises:
            NotFoundError: No such job. ConflictError: It has ended already.
        """
        with self._lock:
            job = self._jobs.get(job_id)
            if job is None:
                raise NotFoundError(f"no job with id {job_id}")
            if job.status in ("done", "failed", "cancelled"):
                raise ConflictError(f"job {job_id} has ended already ({job.status})")
            job.cancel.set()
            future = job.future
        if future is not None:
            future.cancel()  # succeeds for a queued job: its done callback ends it
        return job.view()

    def close(self, timeout: float = 1.0) -> None:
        """Cancel every job and wait up to ``timeout`` s for the running ones to stop (shutdown)."""
        with self._lock:
            jobs = [job for job in self._jobs.values() if job.status in ("queued", "running")]
        for job in jobs:
            try:
                self.cancel(job.id)
            except ConflictError:
                continue
        futures = [job.future for job in jobs if job.future is not None]
        wait_futures(futures, timeout=timeout)
        self._pool.shutdown(wait=False, cancel_futures=True)

    def _end(
        self,
        job: _Job,
        status: str,
        result: Any,
        error: str | None,
        on_end: Callable[[JobView], None] | None,
    ) -> None:
        with self._lock:
            progress = 1.0 if status == "done" else job.progress
            changes = {"status": status, "progress": progress, "result": result, "error": error}
            ended = replace(job.view(), **changes, finished=time.time())  # the view on_end gets and stores
        try:
            if on_end is not None:
                on_end(ended)
        finally:
            with self._lock:
                job.status, job.progress, job.finished = ended.status, ended.progress, ended.finished
                job.result, job.error = ended.result, ended.error

    def _on_cancelled(
        self, job: _Job, future: Future[None], on_end: Callable[[JobView], None] | None
    ) -> None:
        """End a job cancelled while queued (its work never ran)."""
        if future.cancelled():
            self._end(job, "cancelled", None, None, on_end)
