"""One search by name: :func:`improve` runs CMA-ES or PI^BB from a Gaussian over the weights."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np
import numpy.typing as npt

from vmp._validate import SeedLike
from vmp.exceptions import ConfigError
from vmp.improve.cmaes import CMAES
from vmp.improve.pibb import PIBB
from vmp.improve.search import Callback, Improvement, Search, improve_all

#: The searches by name.
METHODS: dict[str, Callable[..., Search]] = {"cmaes": CMAES, "pibb": PIBB}
#: Factor on a generalizer component's (diagonal) variance that gives a search's start covariance
#: (the hit-ball improve experiment's and the studio's "Improve").
START_SPREAD = 100.0


def make_search(
    method: str,
    mean: npt.ArrayLike,
    covariance: npt.ArrayLike,
    batch_size: int,
    rng: SeedLike,
    **options: Any,
) -> Search:
    """The search ``method`` ("cmaes" or "pibb") at N(mean, covariance); ``options`` go to its class.

    Raises:
        ConfigError: An unknown method.
    """
    if method not in METHODS:
        raise ConfigError(f"unknown method {method!r}; choose one of {sorted(METHODS)}")
    return METHODS[method](mean, covariance, batch_size, rng=rng, **options)


def improve(
    initial_mean: npt.ArrayLike,
    initial_cov: npt.ArrayLike,
    evaluate_batch: Callable[[np.ndarray], npt.ArrayLike],
    method: str = "cmaes",
    n_updates: int = 20,
    batch_size: int = 10,
    rng: SeedLike = None,
    callback: Callback | None = None,
    **options: Any,
) -> Improvement:
    """Improve weights from N(initial_mean, initial_cov) by black-box search on their costs.

    Args:
        initial_mean: (D,) start, e.g. a generalizer's most probable weights for the task.
        initial_cov: (D, D) start covariance, e.g. that component's (diagonal) covariance.
        evaluate_batch: Costs (B,) of (B, D) weights, called once per update (lower is better).
        method: "cmaes" or "pibb".
        n_updates: Largest number of updates; B * n_updates evaluations at most.
        batch_size: Weights B per update.
        rng: Seed or generator of the search's draws.
        callback: Called after each update with its index and a one-element list of its
            :class:`~vmp.improve.search.Update`; returning True stops.
        options: The method's own parameters (CMA-ES ``sigma``; PI^BB ``eliteness``, ``decay``, ``floor``).
    """
    search = make_search(method, initial_mean, initial_cov, batch_size, rng, **options)
    return improve_all(
        [search], lambda batch: np.asarray(evaluate_batch(batch[0]))[None], n_updates, callback
    )[0]
