"""Motion generation from a generalizer (thesis sec. 4.3.5).

Either execute the most probable mode, or draw N samples and try them in turn, with the task's
success check, until one succeeds.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from vmp._validate import SeedLike, as_generator
from vmp.exceptions import ConfigError
from vmp.generalize.base import Generalizer

#: Success check of a task: queries (m, n_inputs) and MP weights (m, n_outputs) -> (m,) bool.
SuccessCheck = Callable[[np.ndarray, np.ndarray], np.ndarray]


@dataclass(frozen=True)
class Attempt:
    """Result of trying samples for one query.

    Attributes:
        weights: (n_outputs,) the first successful weights, or the last tried if none succeeded.
        success: Whether any try succeeded.
        tries: How many samples were tried (1-based index of the success, or all of them).
    """

    weights: np.ndarray
    success: bool
    tries: int


def try_samples(
    model: Generalizer,
    query: npt.ArrayLike,
    check: SuccessCheck,
    n_samples: int,
    rng: SeedLike = None,
    include_mode: bool = False,
) -> Attempt:
    """Draw ``n_samples`` weights for one query and return the first that passes ``check``.

    Args:
        model: A fitted generalizer.
        query: (n_inputs,) task parameters.
        check: The task's success check (batched).
        n_samples: Number of candidates N >= 1.
        rng: Seed or generator for the draws.
        include_mode: Try the most probable mode first (it then counts as the first try).
    """
    if not isinstance(n_samples, (int, np.integer)) or n_samples < 1:
        raise ConfigError(f"n_samples must be an integer >= 1, got {n_samples!r}")
    q = np.asarray(query, dtype=float)
    candidates = model.sample(q, int(n_samples), as_generator(rng))
    if include_mode:
        candidates = np.vstack([model.most_probable(q)[None, :], candidates[:-1]])
    passed = np.asarray(check(np.repeat(q[None, :], len(candidates), axis=0), candidates), dtype=bool)
    if passed.any():
        first = int(np.argmax(passed))
        return Attempt(candidates[first], True, first + 1)
    return Attempt(candidates[-1], False, len(candidates))


def success_by_samples(
    model: Generalizer,
    queries: npt.ArrayLike,
    check: SuccessCheck,
    max_samples: int,
    rng: SeedLike = None,
) -> np.ndarray:
    """Success rate against the number of samples tried, 1..max_samples.

    Returns:
        (max_samples,) share of queries for which one of the first s samples succeeds.
    """
    q = np.atleast_2d(np.asarray(queries, dtype=float))
    generator = as_generator(rng)
    draws = model.sample(q, int(max_samples), generator)  # (m, S, n_outputs)
    m, s, d = draws.shape
    passed = np.asarray(check(np.repeat(q, s, axis=0), draws.reshape(m * s, d)), dtype=bool).reshape(m, s)
    return np.cumsum(passed, axis=1).astype(bool).mean(axis=0)
