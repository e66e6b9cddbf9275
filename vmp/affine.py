"""The compiled VMP: an affine map of one Gaussian vector, solved once per via-point change.

With the elementary knots fixed, h^(r)(x) = B_r(x) u + c_r(x) and the inputs are
u = U - Q W + E: the via-point targets U (values and fixed phase derivatives), minus the shape
modulation's contribution Q W at the knots (virtual via-points h* = y* - f(x*), eq. 3.9), plus
the knots' own noise E (soft via-points). Hence for every dimension d

    y_d^(r)(x) = a_r(x)_d + R_r(x) z_d,     R_r = [psi^(r)(x) - B_r(x) Q,  B_r(x)[:, :K]]

with z_d = [w_d; e_d] jointly Gaussian. Start, goal and hard elementary via-points are met by
every sample, since R_0 vanishes there. Conditioning via-points (eq. 3.19) observe this same
affine model, so they and the elementary knots are satisfied together in one linear solve.

Everything but the via-points' values is shared in a :class:`Frame`: the knots' phases, the
prior, the conditioning phases and noise, hence the rows R_r(x) at any queried phases, the
conditioning gain and the posterior covariance (which do not depend on the observed values).
A drag that moves one via-point builds only a new :class:`AffineTrajectory` on the same frame:
a few products with the cached gain.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence

import numpy as np

from vmp import gaussian
from vmp._cache import LRU
from vmp.basis import Basis
from vmp.elementary import Elementary
from vmp.viapoint import ViaPoint

_ATTRIBUTES = {"value": "y", "velocity": "phase_velocity", "acceleration": "phase_acceleration"}
_ROWS_CACHED = 8  # phase arrays whose rows a design keeps (a viewer re-queries the same grid)
_POINTWISE = 8  # arrays up to this many phases (via-points) also cache each phase's rows


class Design:
    """The rows of the affine map at any phases, for fixed knots.

    Args:
        basis: Kernel basis (N kernels).
        elementary: Elementary trajectory with K value knots and M inputs.
        psi: Kernel matrix at phases and derivative order, (n, N) (a cache of the owner's).
    """

    def __init__(
        self, basis: Basis, elementary: Elementary, psi: Callable[[np.ndarray, int], np.ndarray] | None = None
    ) -> None:
        self.basis = basis
        self.elementary = elementary
        self._psi = psi or basis.__call__
        self.n_knots = len(elementary.knots)
        self.width = basis.n_kernels + self.n_knots
        layout = elementary.input_layout()
        self.layout = [(_ATTRIBUTES[kind], k) for kind, k in layout]  # (ViaPoint attribute, knot)
        self._q = np.zeros((len(layout), basis.n_kernels))  # (M, N)
        for order, kind in enumerate(_ATTRIBUTES):
            rows = [row for row, (name, _) in enumerate(layout) if name == kind]
            if rows:
                self._q[rows] = basis(elementary.x_knots[[layout[row][1] for row in rows]], order)
        self._rows: LRU[tuple[np.ndarray, np.ndarray, np.ndarray]] = LRU(_ROWS_CACHED)
        self._points: LRU[tuple[np.ndarray, np.ndarray]] = LRU(4 * _POINTWISE)  # rows of single phases

    @property
    def n_dims(self) -> int:
        return self.elementary.n_dims

    def at(self, x: np.ndarray, order: int = 0) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """At phases x: c_r (n, D), [psi_r - B_r Q, B_r] (n, N + M) and R_r (n, N + K).

        The last few phase arrays queried are cached, read-only, and so are the rows of the last
        few phases of short arrays (the via-points'), from which a short array is put together.
        """
        key = (order, x.tobytes())
        cached = self._rows.get(key)
        if cached is None:
            found = [self._points.get((order, phase)) for phase in x.tolist()] if x.size <= _POINTWISE else []
            points = [point for point in found if point is not None]
            if points and len(points) == x.size:  # via-points added one by one
                c = np.concatenate([point[0] for point in points])
                joined = np.concatenate([point[1] for point in points])
            else:
                c, joined = self._compute(x, order)
                if x.size <= _POINTWISE:
                    for row, phase in enumerate(x.tolist()):
                        self._points.put((order, phase), (c[row : row + 1], joined[row : row + 1]))
            cached = (c, joined, joined[:, : self.width])
            for array in cached:
                array.setflags(write=False)
            self._rows.put(key, cached)
        return cached

    def _compute(self, x: np.ndarray, order: int) -> tuple[np.ndarray, np.ndarray]:
        b, c = self.elementary.design(x, order)
        n_kernels = self.basis.n_kernels
        joined = np.empty((x.size, n_kernels + b.shape[1]))
        np.subtract(self._psi(x, order), b @ self._q, out=joined[:, :n_kernels])
        joined[:, n_kernels:] = b
        return c, joined


class Frame:
    """The value-independent part of a compiled VMP: design, prior and conditioning phases.

    Args:
        design: The rows for the knots.
        knot_sigma: (K, D) standard deviations of the knots (soft elementary via-points).
        weight_mean: (D N,) prior mean of the weights, dimension-major.
        weight_cov: (D N, D N) prior covariance of the weights.
        conditioning_x: (J,) phases of the conditioning via-points.
        conditioning_sigma: (J, D) their standard deviations.
    """

    def __init__(
        self,
        design: Design,
        knot_sigma: np.ndarray,
        weight_mean: np.ndarray,
        weight_cov: np.ndarray,
        conditioning_x: np.ndarray,
        conditioning_sigma: np.ndarray,
    ) -> None:
        self.design = design
        self.basis = design.basis
        self.n_knots, self.width, self.layout = design.n_knots, design.width, design.layout
        n_kernels, n_dims = self.basis.n_kernels, design.n_dims
        self.prior_mean = np.zeros((self.width, n_dims))  # column d is the prior mean of z_d
        self.prior_mean[:n_kernels] = weight_mean.reshape(n_dims, n_kernels).T
        self._weight_cov = weight_cov
        self._knot_var = np.asarray(knot_sigma, dtype=float).reshape(self.n_knots, n_dims) ** 2
        self._cov: np.ndarray | None = None
        self._blocks: np.ndarray | None = None
        self._factor: np.ndarray | None = None
        self.conditioning_x = conditioning_x
        self._observed: gaussian.Observed | None = None
        self._prediction: tuple[np.ndarray, np.ndarray] | None = None
        if conditioning_x.size:
            self._observed = self._observe(conditioning_x, np.asarray(conditioning_sigma, dtype=float))

    @property
    def n_dims(self) -> int:
        return self.design.n_dims

    @property
    def prior_cov(self) -> np.ndarray:
        """(D (N + K), D (N + K)) prior covariance of vec(z), dimension-major."""
        n_kernels, n_dims, width = self.basis.n_kernels, self.n_dims, self.width
        cov = np.zeros((n_dims, width, n_dims, width))
        cov[:, :n_kernels, :, :n_kernels] = self._weight_cov.reshape(n_dims, n_kernels, n_dims, n_kernels)
        knots = n_kernels + np.arange(self.n_knots)
        for d in range(n_dims if self.n_knots else 0):
            cov[d, knots, d, knots] = self._knot_var[:, d]
        return cov.reshape(n_dims * width, n_dims * width)

    @property
    def cov(self) -> np.ndarray:
        """Posterior covariance of vec(z) given the conditioning via-points; built on first use."""
        if self._cov is None:
            prior = self.prior_cov
            self._cov = prior if self._observed is None else self._observed.posterior_cov(prior)
        return self._cov

    @property
    def blocks(self) -> np.ndarray:
        """(N + K, D (N + K)): the blocks of :attr:`cov` on its diagonal (each dimension's own), side by side."""
        if self._blocks is None:
            n_dims, width = self.n_dims, self.width
            diagonal = np.arange(n_dims)
            blocks = self.cov.reshape(n_dims, width, n_dims, width)[diagonal, :, diagonal, :]  # (D, W, W)
            self._blocks = np.ascontiguousarray(blocks.transpose(1, 0, 2).reshape(width, n_dims * width))
        return self._blocks

    @property
    def factor(self) -> np.ndarray:
        """Low-rank square root of :attr:`cov`, built on first use."""
        if self._factor is None:
            self._factor = gaussian.low_rank_factor(self.cov)
        return self._factor

    def posterior_mean(self, u: np.ndarray, targets: np.ndarray) -> np.ndarray:
        """(N + K, D) mean of z given the knot inputs ``u`` (M, D) and conditioning targets (J, D).

        Raises:
            ViaPointError: A hard conditioning via-point lies where the prior has no variance.
        """
        if self._observed is None:
            return self.prior_mean
        if self._prediction is None:  # the prior's y(x_j) without the inputs' term, and B(x_j)
            c, joined, rows = self.design.at(self.conditioning_x)
            self._prediction = (c + rows @ self.prior_mean, joined[:, self.basis.n_kernels :])
        predicted, inputs = self._prediction
        residual = (targets - predicted - inputs @ u).T.ravel()
        shift = self._observed.shift(residual, self._observe_shift)
        return self.prior_mean + shift.reshape(self.n_dims, self.width).T

    def _observe_shift(self, delta: np.ndarray) -> np.ndarray:
        """O delta: the change (D J,) at the conditioning via-points of a change (D W,) of z."""
        rows = self.design.at(self.conditioning_x)[2]
        return (rows @ delta.reshape(self.n_dims, self.width).T).T.ravel()

    def _observe(self, x: np.ndarray, sigma: np.ndarray) -> gaussian.Observed:
        """The conditioning solve at phases x, from the block structure of the prior.

        O = I_D (x) R_J observes every dimension through the same rows, and the weights' prior is
        the only block coupling dimensions, so the cross covariance cov O^T takes one product of
        the (D N D, N) weight covariance with the (N, J) kernel rows: no (D W)^2 matrix is formed.
        """
        n_kernels, n_dims, width = self.basis.n_kernels, self.n_dims, self.width
        _, _, rows = self.design.at(x)
        n_points = x.size
        blocks = np.zeros((n_dims, width, n_dims, n_points))  # cov O^T, (d, w) x (e, j)
        weights = self._weight_cov.reshape(n_dims * n_kernels * n_dims, n_kernels) @ rows[:, :n_kernels].T
        blocks[:, :n_kernels] = weights.reshape(n_dims, n_kernels, n_dims, n_points)
        diagonal = np.arange(n_dims)  # the knots' noise is independent per dimension
        blocks[diagonal, n_kernels:, diagonal] = self._knot_var.T[:, :, None] * rows[:, n_kernels:].T
        cross = blocks.reshape(n_dims * width, n_dims * n_points)
        # O cross, rows ordered (d, j): row (d, j) is R_J[j] applied to block d of cross.
        by_rows = cross.reshape(n_dims, width, -1).transpose(1, 0, 2).reshape(width, -1)  # (W, D D J)
        innovation = (rows @ by_rows).reshape(n_points, n_dims, -1).transpose(1, 0, 2)  # (D, J, D J)
        noise = (sigma**2).T.ravel()  # (D J,), dimension-major
        return gaussian.Observed(cross, innovation.reshape(n_dims * n_points, -1), np.diag(noise))


class AffineTrajectory:
    """Trajectory distribution y = a(x) + R(x) z, z ~ N(mean, cov), for given via-point values.

    Args:
        frame: The shared value-independent part.
        knot_points: The via-points defining the knots, in the elementary's knot order.
        conditioning: The via-points observed through the shape modulation, at the frame's
            conditioning phases.
    """

    def __init__(self, frame: Frame, knot_points: Sequence[ViaPoint], conditioning: Sequence[ViaPoint] = ()):
        self.frame = frame
        self.u = np.array([getattr(knot_points[k], attribute) for attribute, k in frame.layout]).reshape(
            len(frame.layout), frame.n_dims
        )
        targets = np.array([p.y for p in conditioning]) if conditioning else None
        self.mean_z = frame.posterior_mean(self.u, targets) if targets is not None else frame.prior_mean
        # y = c + [psi - B Q, B] [w; u + e]: the knots' noise enters like their inputs.
        n_kernels = frame.basis.n_kernels
        self._joined_mean = np.concatenate([self.mean_z[:n_kernels], self.u])
        self._joined_mean[n_kernels : n_kernels + frame.n_knots] += self.mean_z[n_kernels:]

    @property
    def n_dims(self) -> int:
        return self.frame.n_dims

    @property
    def cov(self) -> np.ndarray:
        """(D (N + K), D (N + K)) covariance of vec(z), dimension-major."""
        return self.frame.cov

    def rows(self, x: np.ndarray, order: int = 0) -> tuple[np.ndarray, np.ndarray]:
        """Offsets a_r(x) (n, D) and shared rows R_r(x) (n, N + K) of the affine map."""
        c, joined, rows = self.frame.design.at(x, order)
        return c + joined[:, self.frame.basis.n_kernels :] @ self.u, rows

    def mean(self, x: np.ndarray, order: int = 0) -> np.ndarray:
        """(n, D) mean of the r-th phase derivative."""
        c, joined, _ = self.frame.design.at(x, order)
        out = joined @ self._joined_mean
        out += c
        return out

    def variance(self, x: np.ndarray, order: int = 0) -> np.ndarray:
        """(n, D) marginal variance of the r-th phase derivative (without observation noise)."""
        _, _, rows = self.frame.design.at(x, order)
        n_dims, width = self.n_dims, self.frame.width
        spread = (rows @ self.frame.blocks).reshape(x.size, n_dims, width)  # R_r Sigma_d per dimension
        out = np.einsum("ndw,nw->nd", spread, rows)
        return np.maximum(out, 0.0)

    def sample(self, x: np.ndarray, n: int, rng: np.random.Generator, order: int = 0) -> np.ndarray:
        """(n, len(x), D) trajectories of the r-th phase derivative drawn from the distribution."""
        offset, rows = self.rows(x, order)
        width = rows.shape[1]
        draws = gaussian.sample(self.mean_z.T.ravel(), self.cov, n, rng, self.frame.factor)
        draws = draws.reshape(n, self.n_dims, width)
        # One product (n_x, width) @ (width, n * D) with the offset added in place, returned as
        # an (n, n_x, D) view: the large result is never copied.
        flat = rows @ np.ascontiguousarray(draws.transpose(2, 0, 1)).reshape(width, n * self.n_dims)
        flat = flat.reshape(x.size, n, self.n_dims)
        flat += offset[:, None, :]
        return flat.transpose(1, 0, 2)
