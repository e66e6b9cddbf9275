"""The default backend: this process or a pool of spawned processes on this machine."""

from __future__ import annotations

import multiprocessing
import os
import sys
from collections.abc import Iterator, Sequence
from contextlib import contextmanager
from typing import Any

from app.batch.backend import Backend, BatchError, JobFunction, call_job

_FUNCTION: JobFunction | None = None
_SHARED: Any = None


def _init_worker(function: JobFunction, shared: Any) -> None:
    global _FUNCTION, _SHARED
    _FUNCTION, _SHARED = function, shared


def _call(indexed: tuple[int, Any]) -> tuple[int, Any]:
    assert _FUNCTION is not None, "worker not initialised"
    index, job = indexed
    return index, call_job(_FUNCTION, _SHARED, job)


@contextmanager
def _torch_threads_restored() -> Iterator[None]:
    """Gives torch back the thread count it had before in-process jobs set it to one."""
    torch = sys.modules.get("torch")
    if torch is None:  # the jobs' code did not load torch: nothing to restore
        yield
        return
    threads = torch.get_num_threads()
    try:
        yield
    finally:
        torch.set_num_threads(threads)


class LocalPool(Backend):
    """Jobs in this process (one worker, or a single job) or in a spawned pool, each worker
    receiving ``shared`` once, at its start. Needs nothing beyond the standard library."""

    name = "local"

    def completed(
        self, function: JobFunction, shared: Any, jobs: Sequence[Any], workers: int
    ) -> Iterator[tuple[int, Any]]:
        if workers < 0:
            raise BatchError(f"workers must be >= 0 (0 = one per CPU), got {workers}")
        count = min(workers or os.cpu_count() or 1, len(jobs))
        if count <= 1:
            with _torch_threads_restored():
                for index, job in enumerate(jobs):
                    yield index, call_job(function, shared, job)
            return
        context = multiprocessing.get_context("spawn")
        with context.Pool(count, _init_worker, (function, shared)) as pool:
            yield from pool.imap_unordered(_call, enumerate(jobs))

    def describe(self) -> str:
        return f"local process pool ({os.cpu_count()} CPUs here)"
