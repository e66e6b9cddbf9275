"""Black-box improvement of MP weights from rollout costs (thesis sec. 6.2.2, RL on top of SL).

A :class:`Search` is a Gaussian over D weights, started at the distribution a generalizer gives
for one task (e.g. its most probable component's mean and covariance). Each update it proposes
a batch of B weight vectors (:meth:`Search.ask`), the caller rolls them out and returns their
costs (:meth:`Search.tell`), and the distribution moves toward lower cost. :func:`improve_all`
drives several searches in lockstep, so one call evaluates all their batches at once (rollouts
in worker processes); :func:`improve` is the one-search case.

Example:
    >>> result = improve(mean, covariance, lambda w: np.linalg.norm(w - goal, axis=1), "pibb", n_updates=30, rng=0)
    >>> result.best_cost, result.history[-1].mean
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import numpy as np
import numpy.typing as npt

from vmp._validate import finite_array
from vmp.exceptions import ConfigError, ShapeError


class Search(ABC):
    """A search distribution over D weights that proposes batches and learns from their costs.

    Args:
        mean: (D,) initial mean of the weights.
        covariance: (D, D) initial covariance, symmetric positive definite (units of weights^2).
        batch_size: Weight vectors B per update (>= 2).

    Raises:
        ShapeError: ``mean`` is not (D,) or ``covariance`` not (D, D).
        NonFiniteError: Either holds NaN or infinity.
        ConfigError: ``covariance`` is not symmetric positive definite, or ``batch_size`` < 2.
    """

    def __init__(self, mean: npt.ArrayLike, covariance: npt.ArrayLike, batch_size: int) -> None:
        mean = finite_array("mean", mean, ndim=1)
        covariance = finite_array("covariance", covariance, ndim=2)
        d = len(mean)
        if d < 1 or covariance.shape != (d, d):
            raise ShapeError(
                f"covariance must have shape ({d}, {d}) for a mean of {d}, got {covariance.shape}"
            )
        if not np.allclose(covariance, covariance.T, rtol=1e-10, atol=0.0):
            raise ConfigError("covariance must be symmetric, got an asymmetric matrix")
        try:
            self._root = np.linalg.cholesky(covariance)  # (D, D) lower, covariance = root root^T
        except np.linalg.LinAlgError as error:
            smallest = float(np.linalg.eigvalsh(covariance).min())
            raise ConfigError(
                f"covariance must be positive definite, got smallest eigenvalue {smallest:.3g}"
            ) from error
        if not isinstance(batch_size, (int, np.integer)) or batch_size < 2:
            raise ConfigError(f"batch_size must be an integer >= 2, got {batch_size!r}")
        self.batch_size = int(batch_size)
        self._start = mean
        self._pending: np.ndarray | None = None

    @property
    def n_weights(self) -> int:
        return len(self._start)

    @property
    @abstractmethod
    def mean(self) -> np.ndarray:
        """(D,) current mean of the search distribution."""

    @property
    @abstractmethod
    def covariance(self) -> np.ndarray:
        """(D, D) current covariance of the search distribution."""

    def ask(self) -> np.ndarray:
        """(B, D) weight vectors to roll out next; :meth:`tell` takes their costs."""
        self._pending = self._propose()
        return self._pending.copy()

    def tell(self, costs: npt.ArrayLike) -> None:
        """Update the distribution from the (B,) costs of the batch :meth:`ask` gave (lower is better).

        Raises:
            ConfigError: No batch is pending (``ask`` was not called since the last ``tell``).
            ShapeError: ``costs`` is not (B,).
            NonFiniteError: A cost is NaN or infinite.
        """
        if self._pending is None:
            raise ConfigError("tell() needs a pending batch: call ask() first")
        costs = finite_array("costs", costs, ndim=1)
        if costs.shape != (self.batch_size,):
            raise ShapeError(f"costs must have shape ({self.batch_size},), got {costs.shape}")
        samples, self._pending = self._pending, None
        self._update(samples, costs)

    @abstractmethod
    def _propose(self) -> np.ndarray:
        """(B, D) new weight vectors drawn from the current distribution."""

    @abstractmethod
    def _update(self, samples: np.ndarray, costs: np.ndarray) -> None:
        """Move the distribution given (B, D) samples and their validated (B,) costs."""


@dataclass(frozen=True)
class Update:
    """One update of a search.

    Attributes:
        mean_cost: Mean cost of the update's batch.
        best_cost: Lowest cost of any weights evaluated so far.
        rollouts: Evaluations spent so far (updates x B).
        mean: (D,) the distribution's mean after the update.
    """

    mean_cost: float
    best_cost: float
    rollouts: int
    mean: np.ndarray


@dataclass
class Improvement:
    """What a search found.

    Attributes:
        history: One :class:`Update` per update done.
        costs: (updates, B) every evaluated cost, in the order evaluated.
        best_weights: (D,) the evaluated weights of lowest cost.
        best_cost: Their cost.
        final_mean: (D,) the distribution's mean at the end (not evaluated).
        final_covariance: (D, D) its covariance at the end.
    """

    history: list[Update] = field(default_factory=list)
    costs: np.ndarray = field(default_factory=lambda: np.empty((0, 0)))
    best_weights: np.ndarray = field(default_factory=lambda: np.empty(0))
    best_cost: float = float("inf")
    final_mean: np.ndarray = field(default_factory=lambda: np.empty(0))
    final_covariance: np.ndarray = field(default_factory=lambda: np.empty((0, 0)))

    @property
    def rollouts(self) -> int:
        """Evaluations spent."""
        return int(self.costs.size)


#: Evaluates the (P, B, D) batches of P searches; returns their (P, B) costs.
EvaluateAll = Callable[[np.ndarray], np.ndarray]
#: Called after each update with its index and the latest :class:`Update` of every search;
#: returning True stops the run there (e.g. a stop button).
Callback = Callable[[int, list[Update]], bool]


def improve_all(
    searches: Sequence[Search], evaluate: EvaluateAll, n_updates: int, callback: Callback | None = None
) -> list[Improvement]:
    """Run P searches in lockstep for up to ``n_updates`` updates, one ``evaluate`` call per update.

    Args:
        searches: Searches with the same D and B.
        evaluate: Costs (P, B) of the (P, B, D) batch, finite.
        n_updates: Largest number of updates (>= 1).
        callback: See :data:`Callback`.

    Returns:
        One :class:`Improvement` per search, in order.

    Raises:
        ConfigError: No searches, differing D or B, or ``n_updates`` < 1.
        ShapeError, NonFiniteError: ``evaluate`` returned costs of the wrong shape or not finite.
    """
    if not searches:
        raise ConfigError("improve_all needs at least one search, got none")
    shapes = {(s.n_weights, s.batch_size) for s in searches}
    if len(shapes) > 1:
        raise ConfigError(f"searches must share (D, B), got {sorted(shapes)}")
    if not isinstance(n_updates, (int, np.integer)) or n_updates < 1:
        raise ConfigError(f"n_updates must be an integer >= 1, got {n_updates!r}")
    results = [Improvement() for _ in searches]
    costs: list[list[np.ndarray]] = [[] for _ in searches]
    for k in range(int(n_updates)):
        batch = np.stack([search.ask() for search in searches])  # (P, B, D)
        batch_costs = finite_array("evaluated costs", evaluate(batch.copy()))
        if batch_costs.shape != batch.shape[:2]:
            raise ShapeError(
                f"evaluate must return costs of shape {batch.shape[:2]}, got {batch_costs.shape}"
            )
        for p, (search, result) in enumerate(zip(searches, results, strict=True)):
            search.tell(batch_costs[p])
            costs[p].append(batch_costs[p])
            best = int(np.argmin(batch_costs[p]))
            if batch_costs[p, best] < result.best_cost:
                result.best_cost, result.best_weights = float(batch_costs[p, best]), batch[p, best]
            result.history.append(
                Update(
                    float(batch_costs[p].mean()), result.best_cost, (k + 1) * search.batch_size, search.mean
                )
            )
        if callback is not None and callback(k, [result.history[-1] for result in results]):
            break
    for search, result, spent in zip(searches, results, costs, strict=True):
        result.costs = np.stack(spent)
        result.final_mean, result.final_covariance = search.mean, search.covariance
    return results
