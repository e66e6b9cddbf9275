"""CMA-ES (Hansen's ``cma`` package) started at a Gaussian over the weights.

The evolution strategy runs in whitened coordinates z, w = mean_0 + L z with L L^T = Sigma_0,
started at z = 0 with step size ``sigma`` and identity covariance: its first batch is drawn from
N(mean_0, sigma^2 Sigma_0), and the full initial covariance shapes the search from the start.
Its random draws come from the given generator (``cma``'s ``randn`` option), never from numpy's
global state, so a seed reproduces a run. The strategy's own stopping criteria are ignored: the
caller decides the budget.
"""

from __future__ import annotations

import cma
import numpy as np
import numpy.typing as npt

from vmp._validate import SeedLike, as_generator
from vmp.exceptions import ConfigError
from vmp.improve.search import Search


class CMAES(Search):
    """Covariance matrix adaptation over the weights, B candidates per update.

    Args:
        mean: (D,) initial mean.
        covariance: (D, D) initial covariance Sigma_0 (the strategy's metric).
        batch_size: Population size B per update (>= 2).
        sigma: Initial step size (> 0) in units of Sigma_0's standard deviations.
        rng: Seed or generator of the draws.

    Raises:
        ConfigError: ``sigma`` is not > 0 (and see :class:`Search`).
    """

    def __init__(
        self,
        mean: npt.ArrayLike,
        covariance: npt.ArrayLike,
        batch_size: int = 10,
        sigma: float = 1.0,
        rng: SeedLike = None,
    ) -> None:
        super().__init__(mean, covariance, batch_size)
        if not sigma > 0.0:
            raise ConfigError(f"sigma must be > 0, got {sigma!r}")
        generator = as_generator(rng)
        options = {
            "popsize": self.batch_size,
            "seed": np.nan,  # leave numpy's global generator alone
            "randn": lambda n, d: generator.standard_normal((n, d)),
            "verbose": -9,
            "verb_log": 0,
            "verb_disp": 0,
        }
        self._strategy = cma.CMAEvolutionStrategy(np.zeros(self.n_weights), float(sigma), options)
        self._asked: list[np.ndarray] = []

    @property
    def mean(self) -> np.ndarray:
        return self._start + self._root @ np.asarray(self._strategy.mean)

    @property
    def covariance(self) -> np.ndarray:
        inner = self._strategy.sigma**2 * np.asarray(self._strategy.sm.covariance_matrix)  # (D, D) in z
        return self._root @ inner @ self._root.T

    def _propose(self) -> np.ndarray:
        self._asked = self._strategy.ask()
        return self._start + np.asarray(self._asked) @ self._root.T  # (B, D)

    def _update(self, samples: np.ndarray, costs: np.ndarray) -> None:
        self._strategy.tell(self._asked, costs.tolist())
