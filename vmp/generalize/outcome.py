"""p(success | q, w) from a model of what the weights do, for tasks judged by where their outcome lands.

A second success discriminator (thesis sec. 6.2.2) for tasks whose check is "the measured
outcome y(w) lies within ``radius`` of the task parameter q" (hit-ball: the ball stops within
10 cm of the target). There y depends on the weights only, never on the target they were aimed
at, so every rollout the system produces labels the same map w -> y: the demonstrations, the
ranking checks and every execution, at whatever target. A classifier of (q, w) has to learn the
target's role from few successes (about one candidate in seven succeeds on hit-ball); this
model learns y from every rollout and puts the target in afterwards, exactly:

    y | w ~ N(mu(w), s(w)^2 I_k),   p(success | q, w) = P(||y - q|| < r) = F(r^2 / s^2; k, ||mu - q||^2 / s^2),

F the non-central chi-square CDF with k degrees of freedom. mu and s come from a Gaussian
process regression of y on the z-scored weights (constant times an ARD squared exponential plus
white noise, hyperparameters by marginal likelihood on a subset of the rollouts, then conditioned
on all of them; the outputs are normalised, and s is the RMS of the k outputs' predictive
standard deviations), so a candidate far from every rollout
gets a wide s and a probability that says so.

Example:
    >>> model = OutcomeModel(radius=0.10).fit(rolled_weights, stops)
    >>> chosen, p = model.choose(mdn.predict(targets), targets, n_samples=10, rng=1)
"""

from __future__ import annotations

import warnings

import numpy as np
import numpy.typing as npt
import scipy.stats
from sklearn.exceptions import ConvergenceWarning
from sklearn.gaussian_process import GaussianProcessRegressor
from sklearn.gaussian_process.kernels import RBF, ConstantKernel, WhiteKernel

from vmp._validate import SeedLike, finite_array, positive
from vmp.exceptions import ConfigError, NotFittedError, ShapeError
from vmp.generalize.base import Mixture
from vmp.generalize.discriminator import candidates, top_ranked


class OutcomeModel:
    """A Gaussian process of the outcome y (k,) of weights w (D,), and the success it implies.

    Args:
        radius: Success radius r around the task parameter, in y's units (> 0).
        max_points: Most rollouts fitted (a seeded subset beyond; the GP costs O(n^3)).
        hyper_points: Rollouts (a seeded subset) whose marginal likelihood chooses the kernel's
            hyperparameters; the GP then conditions on all of them with those fixed. Each
            optimiser step costs O(n^2 D) for the ARD gradient: 1,450 rollouts of 20 weights took
            over 7 min, 500 take a few seconds.
        seed: Seed of those subsets and of the optimiser.
    """

    def __init__(self, radius: float, max_points: int = 3000, hyper_points: int = 500, seed: int = 0) -> None:
        self.radius = positive("radius", radius)
        for name, value in (("max_points", max_points), ("hyper_points", hyper_points)):
            if not isinstance(value, int) or isinstance(value, bool) or value < 2:
                raise ConfigError(f"{name} must be an integer >= 2, got {value!r}")
        self.max_points, self.hyper_points, self.seed = max_points, hyper_points, seed
        self.gp: GaussianProcessRegressor | None = None
        self._mean = self._scale = np.zeros(0)

    def fit(self, weights: npt.ArrayLike, outcomes: npt.ArrayLike) -> OutcomeModel:
        """Learn y from rolled-out weights (n, D) and their measured outcomes (n, k); returns self.

        Raises:
            ShapeError: The shapes disagree.
            ConfigError: Fewer than 2 rollouts.
        """
        w = finite_array("weights", weights, ndim=2)
        y = finite_array("outcomes", outcomes, ndim=2)
        if len(w) != len(y):
            raise ShapeError(f"weights and outcomes must have as many rows, got {len(w)} and {len(y)}")
        if len(w) < 2:
            raise ConfigError(f"an outcome model needs at least 2 rollouts, got {len(w)}")
        rng = np.random.default_rng(self.seed)
        if len(w) > self.max_points:
            keep = np.sort(rng.choice(len(w), self.max_points, replace=False))
            w, y = w[keep], y[keep]
        self._mean = w.mean(axis=0)
        std = w.std(axis=0)
        self._scale = np.where(std > 1e-12, std, 1.0)
        x = (w - self._mean) / self._scale
        signal = ConstantKernel(1.0, (1e-3, 1e4)) * RBF(np.ones(w.shape[1]), (1e-2, 1e5))
        search = GaussianProcessRegressor(
            signal + WhiteKernel(1e-2, (1e-8, 1e1)), normalize_y=True, random_state=self.seed
        )
        chosen = np.sort(rng.choice(len(x), min(self.hyper_points, len(x)), replace=False))
        with warnings.catch_warnings():  # an input y does not depend on takes the largest length scale
            warnings.simplefilter("ignore", ConvergenceWarning)
            search.fit(x[chosen], y[chosen])
        self.gp = GaussianProcessRegressor(search.kernel_, optimizer=None, normalize_y=True).fit(x, y)
        return self

    def predict(self, weights: npt.ArrayLike) -> tuple[np.ndarray, np.ndarray]:
        """The predicted outcome of weights (..., D): mean (..., k) and standard deviation (...)."""
        if self.gp is None:
            raise NotFittedError("OutcomeModel must be fitted before it predicts")
        w = finite_array("weights", weights)
        if w.ndim < 1 or w.shape[-1] != self._mean.shape[0]:
            raise ShapeError(f"weights must end in {self._mean.shape[0]} values, got shape {w.shape}")
        flat = (w.reshape(-1, w.shape[-1]) - self._mean) / self._scale
        mean, std = self.gp.predict(flat, return_std=True)
        mean = mean.reshape(len(flat), -1)
        spread = np.sqrt(np.mean(std.reshape(len(flat), -1) ** 2, axis=1))
        return mean.reshape(*w.shape[:-1], -1), spread.reshape(w.shape[:-1])

    def probability(self, queries: npt.ArrayLike, weights: npt.ArrayLike) -> np.ndarray:
        """(m, n) P(||y - q_i|| < radius) of each candidate (m, n, D) at its query (m, k)."""
        q = finite_array("queries", queries, ndim=2)
        mean, spread = self.predict(weights)
        if mean.ndim != 3 or mean.shape[0] != len(q) or mean.shape[2] != q.shape[1]:
            raise ShapeError(
                f"weights must be (m, n, D) for {len(q)} queries of {q.shape[1]} values, "
                f"got candidates predicting {mean.shape}"
            )
        s2 = np.maximum(spread, 1e-12) ** 2
        offset = np.sum((mean - q[:, None, :]) ** 2, axis=2)
        return np.asarray(scipy.stats.ncx2.cdf(self.radius**2 / s2, df=q.shape[1], nc=offset / s2))

    def choose(
        self,
        mixture: Mixture,
        queries: npt.ArrayLike,
        n_samples: int,
        rng: SeedLike = None,
        modes: bool = True,
    ) -> tuple[np.ndarray, np.ndarray]:
        """The most probable success among each query's K means (if ``modes``) and ``n_samples``
        draws (:func:`~vmp.generalize.discriminator.candidates`): (m, D) weights, (m,) probability."""
        found = candidates(mixture, n_samples, rng, modes)
        return top_ranked(found, self.probability(queries, found.weights))
