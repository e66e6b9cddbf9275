"""Background jobs: a bounded pool, progress, cancellation (queued at once, running cooperatively)."""

from __future__ import annotations

import threading
import time

import pytest

from app.errors import ConflictError, NotFoundError
from app.jobs import Jobs, JobView, Report, Work
from tests.support.waiting import wait_for


def blocking(started: threading.Event, release: threading.Event, steps: int = 1000) -> Work:
    """Work that reports progress until ``release`` is set (then finishes)."""

    def work(report: Report) -> dict[str, int]:
        started.set()
        for step in range(steps):
            report(step / steps)
            if release.wait(timeout=0.01):
                break
        return {"steps": step}

    return work


def test_a_bounded_pool_queues_and_cancels_queued_jobs_at_once():
    jobs = Jobs(max_workers=1)
    ended: list[JobView] = []
    started, release = threading.Event(), threading.Event()
    running = jobs.start("train", "first", blocking(started, release))
    queued = jobs.start("train", "second", lambda report: "never", on_end=ended.append)
    assert started.wait(5.0)
    assert jobs.get(queued.id).status == "queued"
    assert jobs.cancel(queued.id).status == "cancelled"
    assert [(j.id, j.status) for j in ended] == [(queued.id, "cancelled")]  # its on_end ran, its work never
    with pytest.raises(ConflictError, match="ended already"):
        jobs.cancel(queued.id)
    release.set()
    done = wait_for(lambda: jobs.get(running.id) if jobs.get(running.id).status == "done" else None)
    assert done.progress == 1.0 and done.result["steps"] < 1000
    assert sum(t.name.startswith("vmp-job") for t in threading.enumerate()) <= 1
    with pytest.raises(NotFoundError, match="no job with id 99"):
        jobs.cancel(99)
    jobs.close()


def test_a_running_job_stops_at_its_next_progress_report():
    jobs = Jobs(max_workers=2)
    started, release = threading.Event(), threading.Event()
    job = jobs.start("experiment", "long", blocking(started, release))
    assert started.wait(5.0)
    wait_for(lambda: jobs.get(job.id).progress > 0)
    assert jobs.get(job.id).status == "running"
    jobs.cancel(job.id)
    ended = wait_for(lambda: jobs.get(job.id) if jobs.get(job.id).finished else None)
    assert ended.status == "cancelled" and ended.progress < 1.0 and ended.result is None
    jobs.close()


def test_a_failing_job_reports_its_error_and_close_cancels_what_runs():
    jobs = Jobs()

    def fail(report: Report) -> None:
        raise ValueError("bad data")

    failed = jobs.start("train", "broken", fail)
    wait_for(lambda: jobs.get(failed.id).finished)
    assert jobs.get(failed.id).status == "failed" and jobs.get(failed.id).error == "ValueError: bad data"
    started, release = threading.Event(), threading.Event()
    job = jobs.start("train", "long", blocking(started, release))
    assert started.wait(5.0)
    jobs.close(timeout=5.0)
    assert jobs.get(job.id).status == "cancelled"


def test_on_end_runs_before_the_job_shows_as_ended():
    """A poller that waits for the job's end sees what on_end stored (no window between them)."""
    jobs = Jobs(max_workers=1)
    seen: list[tuple[str, str]] = []  # (status on_end was given, status a poller saw meanwhile)
    stored: dict[str, str] = {}

    def on_end(view: JobView) -> None:
        seen.append((view.status, jobs.get(view.id).status))
        time.sleep(0.05)  # a slow store write
        stored["status"] = view.status

    job = jobs.start("train", "one", lambda report: {"ok": True}, on_end=on_end)
    ended = wait_for(lambda: jobs.get(job.id) if jobs.get(job.id).status == "done" else None)
    assert stored == {"status": "done"}  # on_end's effect is there as soon as the job shows done
    assert seen == [("done", "running")]
    assert ended.progress == 1.0 and ended.result == {"ok": True} and ended.finished is not None
