"""Batch work (rollouts, training sets, evaluations) on this machine or on a Ray cluster."""

from app.batch.backend import Backend, BatchError, current, use
from app.batch.choice import BACKENDS, RAY_ADDRESS_ENV, make_backend
from app.batch.local import LocalPool
from app.batch.ray_cluster import RayCluster

__all__ = [
    "BACKENDS",
    "RAY_ADDRESS_ENV",
    "Backend",
    "BatchError",
    "LocalPool",
    "RayCluster",
    "current",
    "make_backend",
    "use",
]
