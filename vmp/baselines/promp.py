"""Probabilistic Movement Primitives (Paraschos et al. 2013, 2018; thesis sec. 2.1.4).

A ProMP encodes y(x) = Psi(x)^T w with w ~ N(mu, Sigma) (eq. 2.27). Each demonstration gets
ridge-regression weights on its own phase points x = 1 - (t - t_0) / (t_end - t_0) (eq. 2.30),
and (mu, Sigma) are their empirical mean and 1/M covariance (eq. 2.29) with the full
covariance across dimensions. The weight vector is dimension-major: w[d N:(d + 1) N] belongs to
dimension d. Via-points condition the distribution (eq. 2.32).
"""

from __future__ import annotations

import copy
from collections.abc import Sequence

import numpy as np
import numpy.typing as npt

from vmp import gaussian
from vmp._validate import finite_array, phases, positive
from vmp.basis import Basis, SquaredExponentialBasis
from vmp.demos import Demonstration, regress_weights, to_phase, weight_statistics
from vmp.exceptions import ConfigError, NotFittedError, ShapeError
from vmp.viapoint import ViaPoint


class ProMP:
    """Probabilistic movement primitive on the linear phase x in [0, 1] (1 = start, 0 = end).

    Args:
        n_dims: Number of dimensions of y.
        n_kernels: Kernels of the default basis (20 if neither this nor ``basis`` is given).
        width: Kernel standard deviation of the default basis in phase units (None: spacing).
        basis: Kernels psi(x) instead of the default normalised squared-exponential basis
            ``SquaredExponentialBasis(n_kernels, width=width, normalized=True)``; give either
            ``basis`` or ``n_kernels`` / ``width``.
        regularization: Ridge coefficient lambda >= 0 of eq. 2.30.
    """

    def __init__(
        self,
        n_dims: int,
        n_kernels: int | None = None,
        width: float | None = None,
        *,
        basis: Basis | None = None,
        regularization: float = 1e-6,
    ) -> None:
        if not isinstance(n_dims, (int, np.integer)) or n_dims < 1:
            raise ConfigError(f"n_dims must be an integer >= 1, got {n_dims!r}")
        if basis is not None and (n_kernels is not None or width is not None):
            raise ConfigError(
                f"give either basis or n_kernels / width, not both; got basis={basis!r}, "
                f"n_kernels={n_kernels!r}, width={width!r}"
            )
        self.n_dims = int(n_dims)
        self.basis = basis or SquaredExponentialBasis(
            20 if n_kernels is None else n_kernels, width=width, normalized=True
        )
        self.regularization = positive("regularization", regularization, allow_zero=True)
        self._mean: np.ndarray | None = None
        self._cov = np.zeros((0, 0))
        self._demo_weights = np.zeros((0, 0))
        self._duration = 1.0

    @property
    def n_weights(self) -> int:
        """Length n_dims * n_kernels of the weight vector."""
        return self.n_dims * self.basis.n_kernels

    def fit(self, demos: Sequence[Demonstration]) -> ProMP:
        """Learn (mu, Sigma) from demonstrations.

        Args:
            demos: List of ``(t, y)`` pairs, t (n_steps,) strictly increasing times in [s] and
                y (n_steps, n_dims); each demo may have its own length and time stamps.

        Returns:
            self.
        """
        phase_demos = to_phase(demos, self.n_dims)
        weights = [regress_weights(self.basis, d.x, d.y, self.regularization) for d in phase_demos]
        self._mean, self._cov = weight_statistics(weights)
        self._demo_weights = np.stack([w.T.ravel() for w in weights])  # (M, D N)
        self._duration = float(np.mean([d.duration for d in phase_demos]))
        return self

    def _fitted(self) -> np.ndarray:
        if self._mean is None:
            raise NotFittedError("ProMP is not fitted; call fit(demos) first")
        return self._mean

    @property
    def weight_mean(self) -> np.ndarray:
        """(n_weights,) mean mu of the weights."""
        return self._fitted().copy()

    @property
    def weight_cov(self) -> np.ndarray:
        """(n_weights, n_weights) covariance Sigma of the weights."""
        self._fitted()
        return self._cov.copy()

    @property
    def demo_weights(self) -> np.ndarray:
        """(n_demos, n_weights) ridge-regression weights of each demonstration."""
        self._fitted()
        return self._demo_weights.copy()

    @property
    def duration(self) -> float:
        """Mean demonstration duration T in [s]; time derivatives are d^k y/dt^k = (-1/T)^k d^k y/dx^k."""
        self._fitted()
        return self._duration

    def _design(self, x: npt.ArrayLike, order: int) -> np.ndarray:
        """(n, N) kernel matrix (or its derivative) at validated phases."""
        return self.basis(phases("x", x), order)

    def mean(self, x: npt.ArrayLike, order: int = 0) -> np.ndarray:
        """(n, n_dims) mean d^k y / dx^k (k = ``order`` in 0, 1, 2) at the phases ``x`` (n,)."""
        mean = self._fitted()
        return self._design(x, order) @ mean.reshape(self.n_dims, -1).T

    def std(self, x: npt.ArrayLike, order: int = 0) -> np.ndarray:
        """(n, n_dims) standard deviation of d^k y / dx^k at the phases ``x`` (n,)."""
        self._fitted()
        psi = self._design(x, order)  # (n, N)
        dims = np.arange(self.n_dims)
        n = self.basis.n_kernels
        blocks = self._cov.reshape(self.n_dims, n, self.n_dims, n)[dims, :, dims, :]  # (D, N, N)
        variance = np.einsum("ki,dij,kj->kd", psi, blocks, psi)
        return np.sqrt(np.clip(variance, 0.0, None))

    def sample(self, x: npt.ArrayLike, n: int, rng: np.random.Generator, order: int = 0) -> np.ndarray:
        """Draw ``n`` trajectories: (n, len(x), n_dims) values of d^k y / dx^k at phases ``x``."""
        mean = self._fitted()
        if not isinstance(n, (int, np.integer)) or n < 1:
            raise ConfigError(f"n must be an integer >= 1, got {n!r}")
        if not isinstance(rng, np.random.Generator):
            raise ConfigError(f"rng must be a numpy.random.Generator, got {type(rng).__name__}")
        weights = gaussian.sample(mean, self._cov, int(n), rng).reshape(n, self.n_dims, -1)  # (n, D, N)
        return np.einsum("ki,sdi->skd", self._design(x, order), weights)

    def condition(self, x: npt.ArrayLike, y: npt.ArrayLike, sigma: npt.ArrayLike = 0.0) -> ProMP:
        """Return a new ProMP conditioned on via-points (eq. 2.32); this one is unchanged.

        Args:
            x: Phase or (m,) phases in [0, 1].
            y: (n_dims,) value for one phase, or (m, n_dims) values.
            sigma: Standard deviation >= 0 of the via-points, broadcastable to (m, n_dims);
                0 makes them hard (the mean and every sample pass exactly).

        Raises:
            ViaPointError: A hard via-point where the distribution has no variance.
        """
        self._fitted()
        xs = phases("x", x)
        values = finite_array("y", y)
        if values.ndim <= 1 and (xs.size == 1 or self.n_dims == 1) and values.size == xs.size * self.n_dims:
            values = values.reshape(xs.size, self.n_dims)
        if values.shape != (xs.size, self.n_dims):
            raise ShapeError(
                f"y must have shape ({xs.size}, {self.n_dims}) for {xs.size} phases, got {values.shape}"
            )
        try:
            sigmas = np.broadcast_to(finite_array("sigma", sigma), values.shape)
        except ValueError as error:
            raise ShapeError(
                f"sigma must broadcast to {values.shape}, got shape {np.shape(sigma)}"
            ) from error
        return self.condition_on(
            [ViaPoint(xi, yi, si) for xi, yi, si in zip(xs, values, sigmas, strict=True)]
        )

    def condition_on(self, via_points: Sequence[ViaPoint]) -> ProMP:
        """Return a new ProMP conditioned on all ``via_points`` at once (eq. 2.32).

        Phase derivatives a via-point fixes (``phase_velocity``, ``phase_acceleration``) are
        conditioned on as hard observations of Psi'(x)^T w and Psi''(x)^T w.
        """
        mean = self._fitted()
        rows, values, noise = [], [], []
        eye = np.eye(self.n_dims)
        for point in via_points:
            if point.n_dims != self.n_dims:
                raise ShapeError(f"via-point at x={point.x} has {point.n_dims} dims, the ProMP {self.n_dims}")
            observed = [(point.y, 0, np.asarray(point.sigma) ** 2)]
            for order, value in ((1, point.phase_velocity), (2, point.phase_acceleration)):
                if value is not None:
                    observed.append((value, order, np.zeros(self.n_dims)))
            for value, order, variance in observed:
                rows.append(np.kron(eye, self.basis(np.array([point.x]), order)))  # (D, D N)
                values.append(value)
                noise.append(variance)
        if not rows:
            return copy.deepcopy(self)
        post_mean, post_cov = gaussian.condition(
            mean, self._cov, np.vstack(rows), np.concatenate(values), np.concatenate(noise)
        )
        result = copy.deepcopy(self)
        result._mean, result._cov = post_mean, post_cov
        return result
