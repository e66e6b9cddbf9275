"""The compiled VMP: an affine map of one Gaussian vector, solved once per via-point change.

With the elementary knots fixed, h^(r)(x) = B_r(x) u + c_r(x) and the inputs are
u = U - Q W + E: the via-point targets U (values and fixed phase derivatives), minus the shape
modulation's contribution Q W at the knots (virtual via-points h* = y* - f(x*), eq. 3.9), plus
the knots' own noise E (soft via-points). Hence for every dimension d

    y_d^(r)(x) = a_r(x)_d + R_r(x) z_d,     R_r = [psi^(r)(x) - B_r(x) Q,  B_r(x)[:, :K]]

with z_d = [w_d; e_d] jointly Gaussian. Start, goal and hard elementary via-points are met by
every sample, since R_0 vanishes there. Conditioning via-points (eq. 3.19) observe this same
affine model, so they and the elementary knots are satisfied together in one linear solve.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence

import numpy as np

from vmp import gaussian
from vmp.basis import Basis
from vmp.elementary import Elementary
from vmp.viapoint import ViaPoint


class AffineTrajectory:
    """Trajectory distribution y = a(x) + R(x) z, z ~ N(mean, cov), built from via-points.

    Args:
        basis: Kernel basis (N kernels).
        elementary: Elementary trajectory with K value knots (and M inputs).
        knot_points: The via-points defining the knots, in the elementary's knot order.
        weight_mean: (D N,) prior mean of the weights, dimension-major.
        weight_cov: (D N, D N) prior covariance of the weights.
        conditioning: Via-points observed through the shape modulation.
    """

    def __init__(
        self,
        basis: Basis,
        elementary: Elementary,
        knot_points: Sequence[ViaPoint],
        weight_mean: np.ndarray,
        weight_cov: np.ndarray,
        conditioning: Sequence[ViaPoint] = (),
        psi: Callable[[np.ndarray, int], np.ndarray] | None = None,
    ) -> None:
        self.basis = basis
        self._psi = psi or basis.__call__
        self._rows_cache: dict[tuple[int, bytes], tuple[np.ndarray, np.ndarray]] = {}
        self.elementary = elementary
        n_kernels, n_dims = basis.n_kernels, elementary.n_dims
        self.n_knots = len(elementary.knots)
        layout = elementary.input_layout()
        self._q = np.zeros((len(layout), n_kernels))  # (M, N)
        self._u = np.zeros((len(layout), n_dims))  # (M, D)
        knot_x = np.array([p.x for p in knot_points])
        attributes = {"value": "y", "velocity": "phase_velocity", "acceleration": "phase_acceleration"}
        for order, (name, attribute) in enumerate(attributes.items()):
            rows = [row for row, (kind, _) in enumerate(layout) if kind == name]
            if rows:
                knots = [layout[row][1] for row in rows]
                self._q[rows] = basis(knot_x[knots], order)
                self._u[rows] = np.stack([getattr(knot_points[k], attribute) for k in knots])
        width = n_kernels + self.n_knots
        self.mean_z = np.zeros((width, n_dims))  # column d is the mean of z_d
        self.mean_z[:n_kernels] = weight_mean.reshape(n_dims, n_kernels).T
        self._prior_cov = (weight_cov, np.array([np.asarray(p.sigma) ** 2 for p in knot_points]))
        self._cov: np.ndarray | None = None
        self._factor: np.ndarray | None = None  # low-rank square root of cov, built on first sample
        if conditioning:
            self._condition(conditioning)

    @property
    def n_dims(self) -> int:
        return self.elementary.n_dims

    def rows(self, x: np.ndarray, order: int = 0) -> tuple[np.ndarray, np.ndarray]:
        """Offsets a_r(x) (n, D) and shared rows R_r(x) (n, N + K) of the affine map.

        The last few phase arrays queried are cached (a viewer re-queries the same grid).
        """
        key = (order, x.tobytes())
        cached = self._rows_cache.get(key)
        if cached is not None:
            return cached
        b, c = self.elementary.design(x, order)
        phi = self._psi(x, order) - b @ self._q  # (n, N)
        result = (b @ self._u + c, np.hstack([phi, b[:, : self.n_knots]]))
        for array in result:
            array.setflags(write=False)
        if len(self._rows_cache) >= 4:
            self._rows_cache.pop(next(iter(self._rows_cache)))
        self._rows_cache[key] = result
        return result

    def mean(self, x: np.ndarray, order: int = 0) -> np.ndarray:
        """(n, D) mean of the r-th phase derivative."""
        offset, rows = self.rows(x, order)
        return offset + rows @ self.mean_z

    @property
    def cov(self) -> np.ndarray:
        """(D (N + K), D (N + K)) covariance of vec(z), dimension-major; built on first use."""
        if self._cov is None:
            self._cov = self._prior_covariance()
        return self._cov

    def variance(self, x: np.ndarray, order: int = 0) -> np.ndarray:
        """(n, D) marginal variance of the r-th phase derivative (without observation noise)."""
        _, rows = self.rows(x, order)
        width = rows.shape[1]
        out = np.empty((x.size, self.n_dims))
        for d in range(self.n_dims):
            block = self.cov[d * width : (d + 1) * width, d * width : (d + 1) * width]
            out[:, d] = np.einsum("nk,kl,nl->n", rows, block, rows)
        return np.clip(out, 0.0, None)

    def sample(self, x: np.ndarray, n: int, rng: np.random.Generator, order: int = 0) -> np.ndarray:
        """(n, len(x), D) trajectories of the r-th phase derivative drawn from the distribution."""
        offset, rows = self.rows(x, order)
        width = rows.shape[1]
        if self._factor is None:
            self._factor = gaussian.low_rank_factor(self.cov)
        draws = gaussian.sample(self.mean_z.T.ravel(), self.cov, n, rng, self._factor)
        draws = draws.reshape(n, self.n_dims, width)
        # One product (n_x, width) @ (width, n * D) with the offset added in place, returned as
        # an (n, n_x, D) view: the large result is never copied.
        flat = rows @ np.ascontiguousarray(draws.transpose(2, 0, 1)).reshape(width, n * self.n_dims)
        flat = flat.reshape(x.size, n, self.n_dims)
        flat += offset[:, None, :]
        return flat.transpose(1, 0, 2)

    def _prior_covariance(self) -> np.ndarray:
        weight_cov, knot_var = self._prior_cov
        n_kernels, n_dims = self.basis.n_kernels, self.n_dims
        width = n_kernels + self.n_knots
        cov = np.zeros((n_dims, width, n_dims, width))
        cov[:, :n_kernels, :, :n_kernels] = weight_cov.reshape(n_dims, n_kernels, n_dims, n_kernels)
        knots = n_kernels + np.arange(self.n_knots)
        for d in range(n_dims if self.n_knots else 0):
            cov[d, knots, d, knots] = knot_var[:, d]
        return cov.reshape(n_dims * width, n_dims * width)

    def _condition(self, points: Sequence[ViaPoint]) -> None:
        """Condition z on y(x_j) = y_j + noise for every conditioning via-point (eq. 3.19)."""
        x = np.array([p.x for p in points])
        offset, rows = self.rows(x)  # (J, D), (J, width)
        n_points, width = rows.shape
        n_dims = self.n_dims
        observation = np.zeros((n_points * n_dims, n_dims * width))
        for d in range(n_dims):
            observation[d * n_points : (d + 1) * n_points, d * width : (d + 1) * width] = rows
        targets = np.stack([p.y for p in points])  # (J, D)
        value = (targets - offset).T.ravel()
        noise = np.diag((np.stack([np.asarray(p.sigma) for p in points]) ** 2).T.ravel())
        mean, cov = gaussian.condition(self.mean_z.T.ravel(), self.cov, observation, value, noise)
        self.mean_z = mean.reshape(n_dims, width).T
        self._cov = cov
