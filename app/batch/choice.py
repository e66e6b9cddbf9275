"""Choosing a backend by name, as the command line does (``--backend``, ``--ray-address``)."""

from __future__ import annotations

import os
from collections.abc import Mapping

from app.batch.backend import Backend, BatchError
from app.batch.local import LocalPool
from app.batch.ray_cluster import RayCluster

#: Backend name -> where its jobs run.
BACKENDS: dict[str, str] = {
    "local": "this machine: this process or a pool of spawned processes (the default)",
    "ray": "Ray tasks on the cluster at --ray-address (or RAY_ADDRESS), else on a local Ray instance",
}
#: Environment variable holding the Ray address when ``--ray-address`` is not given.
RAY_ADDRESS_ENV = "RAY_ADDRESS"


def make_backend(
    name: str, ray_address: str | None = None, environ: Mapping[str, str] = os.environ
) -> Backend:
    """The backend ``name`` (a key of :data:`BACKENDS`), not yet connected (``with`` connects it).

    Args:
        name: ``local`` or ``ray``.
        ray_address: The Ray cluster's address; only with ``ray``. None: ``environ[RAY_ADDRESS]``,
            else a local Ray instance.
        environ: Where ``RAY_ADDRESS`` is read.

    Raises:
        BatchError: An unknown name, a malformed address, or an address given to ``local``.
    """
    if name not in BACKENDS:
        raise BatchError(f"unknown backend {name!r}; choose one of {sorted(BACKENDS)}")
    if name == "local":
        if ray_address is not None:
            raise BatchError(f"a Ray address ({ray_address!r}) needs the ray backend, not {name!r}")
        return LocalPool()
    return RayCluster(ray_address or environ.get(RAY_ADDRESS_ENV) or None)
