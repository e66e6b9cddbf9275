"""The Ray backend: every job a Ray task, on a local Ray instance or on a cluster by its address.

``shared`` goes into the object store once per batch (``ray.put``) and every task reads it from
there; results come back through a ``ray.wait`` loop as they finish. ``ray`` is imported only
when a batch first runs here, so the default path needs no Ray (``pip install 'vmp-studio[ray]'``).
"""

from __future__ import annotations

import socket
from collections.abc import Iterator, Sequence
from typing import Any

from app.batch.backend import Backend, BatchError, JobFunction, call_job

#: Seconds a cluster address has to accept a TCP connection before it counts as silent.
CONNECT_TIMEOUT = 5.0
#: Longest wait in [s] between two looks at the finished tasks (the progress bar's refresh).
WAIT_PERIOD = 0.25
_FORMS = "HOST:PORT (the address `ray start --head` prints), ray://HOST:PORT (Ray Client) or auto"


def _host_port(address: str) -> tuple[str, int]:
    """(host, port) of ``HOST:PORT`` or ``ray://HOST:PORT``; a BatchError names any other form."""
    host, sep, port = address.removeprefix("ray://").rpartition(":")
    if not sep or not host or not port.isdigit() or not 0 < int(port) < 65536:
        raise BatchError(f"a Ray address is {_FORMS}; got {address!r}")
    return host.strip("[]"), int(port)


class RayCluster(Backend):
    """Jobs as Ray tasks (one CPU each) on the cluster at ``address``, or on a new local instance.

    Args:
        address: ``HOST:PORT``, ``ray://HOST:PORT`` or ``auto``; None starts a local instance
            with one worker per CPU (and stops it on :meth:`close`).
    """

    name = "ray"

    def __init__(self, address: str | None = None) -> None:
        if address is not None and address != "auto":
            _host_port(address)
        self.address = address
        self._owned = False
        self._task: Any = None

    def connect(self) -> None:
        """Connect (or start the local instance); a BatchError names a silent or refused address."""
        if self._task is not None:
            return
        try:
            import ray
        except ImportError as error:
            raise BatchError(
                "the ray backend needs the ray package: pip install 'vmp-studio[ray]'"
            ) from error
        if self.address is not None and self.address != "auto":
            host, port = _host_port(self.address)
            try:  # ray.init retries a silent address for minutes
                socket.create_connection((host, port), CONNECT_TIMEOUT).close()
            except OSError as error:
                raise BatchError(
                    f"no Ray cluster answers at {self.address!r} ({error}); start one with "
                    "`ray start --head` and give the address it prints, or leave the address out "
                    "for a local instance"
                ) from error
        if ray.is_initialized():  # a connection this process already has (e.g. a test's)
            self._check_same_cluster(ray.get_runtime_context().gcs_address)
        else:
            try:
                ray.init(address=self.address or "local", include_dashboard=False)
            except ConnectionError as error:
                raise BatchError(f"cannot connect to the Ray cluster at {self.address!r}: {error}") from error
            self._owned = True
        self._task = ray.remote(num_cpus=1)(call_job)

    def _check_same_cluster(self, connected: str) -> None:
        if self.address is None or self.address == "auto" or self.address.startswith("ray://"):
            return
        _, port = _host_port(self.address)
        if connected.rpartition(":")[2] != str(port):
            raise BatchError(
                f"this process is already connected to Ray at {connected!r}, not {self.address!r}"
            )

    def completed(
        self, function: JobFunction, shared: Any, jobs: Sequence[Any], workers: int
    ) -> Iterator[tuple[int, Any]]:
        import ray

        self.connect()
        stored = ray.put(shared)  # once: every task reads the same object
        pending = {self._task.remote(function, stored, job): index for index, job in enumerate(jobs)}
        # When a job fails or the caller stops, the rest run to their end and are dropped: no
        # ray.cancel, which aborts this process when a task it cancels is just finishing (a check
        # failure in Ray's task manager, "Tried to complete task that was not pending", seen with
        # Ray 2.60 in this project's tests).
        while pending:
            ready, _ = ray.wait(list(pending), num_returns=len(pending), timeout=WAIT_PERIOD)
            for ref, result in zip(ready, ray.get(ready), strict=True):
                yield pending.pop(ref), result

    def describe(self) -> str:
        import ray

        self.connect()
        cpus = int(ray.cluster_resources().get("CPU", 0))
        where = "a local Ray instance" if self.address is None else f"Ray at {self.address}"
        return f"{where} ({cpus} CPUs)"

    def close(self) -> None:
        """Disconnect; a local instance this backend started stops with it."""
        if self._task is None:
            return
        import ray

        self._task = None
        if self._owned:
            ray.shutdown()
            self._owned = False
