"""PI^BB: reward-weighted averaging with a decaying exploration (Stulp and Sigaud 2012, as in dmpbbo).

Each update draws B weight vectors from N(mean, s_k^2 Sigma_0), turns their costs into weights
exp(-h (c - min c) / (max c - min c)) (normalised; equal when all costs are equal), and takes
the weighted average of the samples as the new mean. The covariance shrinks by ``decay^2`` per
update (dmpbbo's UpdaterCovarDecay, C_new = decay^2 C), down to ``floor^2`` times the initial
one, so the search keeps exploring.
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

from vmp._validate import SeedLike, as_generator, finite_array
from vmp.exceptions import ConfigError
from vmp.improve.search import Search


def pibb_weights(costs: npt.ArrayLike, eliteness: float) -> np.ndarray:
    """(B,) normalised weights exp(-h (c - min) / (max - min)) of (B,) costs; h = ``eliteness``."""
    costs = finite_array("costs", costs, ndim=1)
    spread = costs.max() - costs.min()
    if spread == 0.0:
        return np.full(len(costs), 1.0 / len(costs))
    weights = np.exp(-eliteness * (costs - costs.min()) / spread)
    return weights / weights.sum()


class PIBB(Search):
    """Reward-weighted averaging over a Gaussian whose covariance decays to a floor.

    Args:
        mean: (D,) initial mean.
        covariance: (D, D) initial covariance Sigma_0.
        batch_size: Samples B per update (>= 2).
        eliteness: h in the exponent (> 0; dmpbbo's default 10): larger trusts the best more.
        decay: Factor (0, 1] on the standard deviation per update.
        floor: Smallest factor (0, 1] on the initial standard deviation.
        rng: Seed or generator of the samples.

    Raises:
        ConfigError: ``eliteness``, ``decay`` or ``floor`` out of range (and see :class:`Search`).
    """

    def __init__(
        self,
        mean: npt.ArrayLike,
        covariance: npt.ArrayLike,
        batch_size: int = 10,
        eliteness: float = 10.0,
        decay: float = 0.9,
        floor: float = 0.1,
        rng: SeedLike = None,
    ) -> None:
        super().__init__(mean, covariance, batch_size)
        if not eliteness > 0.0:
            raise ConfigError(f"eliteness must be > 0, got {eliteness!r}")
        for name, value in (("decay", decay), ("floor", floor)):
            if not 0.0 < value <= 1.0:
                raise ConfigError(f"{name} must lie in (0, 1], got {value!r}")
        self.eliteness, self.decay, self.floor = float(eliteness), float(decay), float(floor)
        self._rng = as_generator(rng)
        self._mean = self._start.copy()
        self._updates = 0

    @property
    def scale(self) -> float:
        """Current factor s_k = max(decay^k, floor) on the initial standard deviation."""
        return max(self.decay**self._updates, self.floor)

    @property
    def mean(self) -> np.ndarray:
        return self._mean.copy()

    @property
    def covariance(self) -> np.ndarray:
        return self.scale**2 * self._root @ self._root.T

    def _propose(self) -> np.ndarray:
        normal = self._rng.standard_normal((self.batch_size, self.n_weights))  # (B, D)
        return self._mean + self.scale * normal @ self._root.T

    def _update(self, samples: np.ndarray, costs: np.ndarray) -> None:
        self._mean = pibb_weights(costs, self.eliteness) @ samples  # (D,)
        self._updates += 1
