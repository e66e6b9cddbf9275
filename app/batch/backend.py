"""The execution interface of batch work: independent jobs run somewhere, results in job order.

A batch is ``[function(shared, job) for job in jobs]``: hit-ball rollouts, the training sets of
an experiment, the evaluations of a policy-improvement step. A :class:`Backend` decides where the
jobs run (this process, a local process pool, a Ray cluster) and hands results back as they
finish; :meth:`Backend.map` puts them in job order, so a batch's result does not depend on the
backend or on the number of workers. The backend a batch uses unless told otherwise is the one
:func:`use` selects (the local pool by default), so a command line can move every batch of a
run onto a cluster without threading the choice through each experiment.
"""

from __future__ import annotations

import sys
from abc import ABC, abstractmethod
from collections.abc import Callable, Iterator, Sequence
from contextlib import contextmanager
from contextvars import ContextVar
from typing import Any, TypeVar

from vmp.exceptions import VmpError

Job = TypeVar("Job")
Result = TypeVar("Result")
#: ``function(shared, job) -> result``; module-level, so workers elsewhere find it by name.
JobFunction = Callable[[Any, Any], Any]


class BatchError(VmpError, ValueError):
    """A backend cannot be chosen or reached: an unknown name, a bad worker count, a silent address."""


def call_job(function: JobFunction, shared: Any, job: Any) -> Any:
    """``function(shared, job)`` in a worker, with torch on one thread if the job's code loaded it.

    The experiments' networks are small and full-batch, where one thread is fastest; it is also
    what the in-process path uses, so every backend computes the same floating-point sums.
    """
    if "torch" in sys.modules:
        torch = sys.modules["torch"]
        if torch.get_num_threads() != 1:
            torch.set_num_threads(1)
    return function(shared, job)


class Backend(ABC):
    """Where the jobs of a batch run. A context manager: ``with`` connects and releases it."""

    #: Name on the command line (``--backend NAME``).
    name: str

    @abstractmethod
    def completed(
        self, function: JobFunction, shared: Any, jobs: Sequence[Any], workers: int
    ) -> Iterator[tuple[int, Any]]:
        """``(index, function(shared, jobs[index]))`` for every job, in the order they finish.

        Args:
            function: A module-level function of ``(shared, job)``.
            shared: Data every job needs; sent once per worker or stored once, not per job.
            jobs: The jobs, each sent to the worker that runs it.
            workers: Processes of a local pool (0 = one per CPU, 1 = this process); a cluster
                spreads the jobs over all its CPUs.

        Raises:
            Exception: The first error a job raised, with its type and message.
        """

    def map(
        self,
        function: Callable[[Any, Job], Result],
        shared: Any,
        jobs: Sequence[Job],
        workers: int = 0,
        advance: Callable[[int], None] | None = None,
    ) -> list[Result]:
        """``[function(shared, job) for job in jobs]``, calling ``advance(1)`` as each job finishes."""
        results: list[Any] = [None] * len(jobs)
        for index, result in self.completed(function, shared, jobs, workers):
            results[index] = result
            if advance is not None:
                advance(1)
        return results

    @abstractmethod
    def describe(self) -> str:
        """One line on where the jobs run (and on how many CPUs), for a table or a log."""

    def connect(self) -> None:  # noqa: B027 - a backend without resources has nothing to open
        """Open what the backend needs (a cluster connection) or fail by name; the base needs nothing."""

    def close(self) -> None:  # noqa: B027
        """Release what :meth:`connect` opened."""

    def __enter__(self) -> Backend:
        self.connect()
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


_CURRENT: ContextVar[Backend | None] = ContextVar("batch_backend", default=None)


def current() -> Backend:
    """The backend batches use unless given one: the innermost :func:`use`, else the local pool."""
    chosen = _CURRENT.get()
    if chosen is None:
        from app.batch.local import LocalPool

        return LocalPool()
    return chosen


@contextmanager
def use(backend: Backend) -> Iterator[Backend]:
    """Make ``backend`` the one batches use in this context (thread, task) while the block runs."""
    token = _CURRENT.set(backend)
    try:
        yield backend
    finally:
        _CURRENT.reset(token)
