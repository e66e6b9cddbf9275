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

import functools
from collections.abc import Callable, Sequence

import numpy as np

from vmp import gaussian
from vmp._cache import LRU, PhaseLRU
from vmp.basis import Basis
from vmp.elementary import Elementary
from vmp.viapoint import ViaPoint

_ATTRIBUTES = {"value": "y", "velocity": "phase_velocity", "acceleration": "phase_acceleration"}
_ROWS_CACHED = 8  # phase arrays whose rows a design keeps (a viewer re-queries the same grid)
_POINTWISE = 8  # arrays up to this many phases are via-points' (kept by phase, not as grids)


@functools.cache
def _identity(n: int) -> np.ndarray:
    """A read-only (n, n) identity, shared (a drag builds a trajectory per event)."""
    eye = np.eye(n)
    eye.setflags(write=False)
    return eye


class KernelRows:
    """A kernel basis evaluated at phase grids, the last few grids kept read-only.

    Args:
        basis: The kernel basis (N kernels).
    """

    def __init__(self, basis: Basis) -> None:
        self.basis = basis
        self._grids: PhaseLRU[np.ndarray] = PhaseLRU(_ROWS_CACHED)

    def __call__(self, x: np.ndarray, order: int = 0) -> np.ndarray:
        """(n, N) kernel values (order 0) or phase derivatives at the phases x (n,)."""
        if x.size <= _POINTWISE:  # via-points' phases: cheap, and they would push the grids out
            return self.basis(x, order)
        values = self._grids.get(order, x)
        if values is None:
            values = self._grids.put(order, x, self.basis(x, order))
            values.setflags(write=False)
        return values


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
        self.n_inputs = len(layout)
        self.q = np.zeros((len(layout), basis.n_kernels))  # (M, N): the kernels at the knots' inputs
        for order, kind in enumerate(_ATTRIBUTES):
            rows = [row for row, (name, _) in enumerate(layout) if name == kind]
            if rows:
                self.q[rows] = basis(elementary.x_knots[[layout[row][1] for row in rows]], order)
        self._rows: PhaseLRU[np.ndarray] = PhaseLRU(_ROWS_CACHED)

    @property
    def n_dims(self) -> int:
        return self.elementary.n_dims

    def at(self, x: np.ndarray, order: int = 0) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """At phases x: c_r (n, D), [psi_r - B_r Q, B_r] (n, N + M) and R_r (n, N + K).

        All three are views of :meth:`stacked`.
        """
        stacked = self.stacked(x, order)
        n_joined = self.basis.n_kernels + self.n_inputs
        return stacked[:, n_joined:], stacked[:, :n_joined], stacked[:, : self.width]

    def stacked(self, x: np.ndarray, order: int = 0) -> np.ndarray:
        """(n, N + M + D) [psi_r - B_r Q, B_r, c_r] at phases x; the last few phase arrays are cached, read-only."""
        cached = self._rows.get(order, x)
        if cached is None:
            cached = self._rows.put(order, x, self._compute(x, order))
            cached.setflags(write=False)
        return cached

    def _compute(self, x: np.ndarray, order: int) -> np.ndarray:
        """[psi_r - B_r Q, B_r, c_r] at phases x, (n, N + M + D)."""
        b, c = self.elementary.design(x, order)
        n_kernels = self.basis.n_kernels
        n_joined = n_kernels + b.shape[1]
        stacked = np.empty((x.size, n_joined + c.shape[1]))
        shape = stacked[:, :n_kernels]
        np.matmul(b, self.q, out=shape)
        np.subtract(self._psi(x, order), shape, out=shape)
        stacked[:, n_kernels:n_joined] = b
        stacked[:, n_joined:] = c
        return stacked


class Observation:
    """The prior of z observed through the affine model at a few phases x_J (order 0).

    Attributes:
        rows: (J, N + K) the shared rows R(x_J).
        inputs: (J, M) B(x_J), the rows of the knot inputs.
        predicted: (J, D) the prior mean's c(x_J) + R(x_J) mean_z (without the inputs' term).
        cross: (D (N + K), D J) cov O^T, columns ordered (dimension, phase).
        innovation: (D J, D J) O cov O^T, without observation noise.
    """

    __slots__ = ("cross", "innovation", "inputs", "predicted", "rows")

    def __init__(
        self,
        rows: np.ndarray,
        inputs: np.ndarray,
        predicted: np.ndarray,
        cross: np.ndarray,
        innovation: np.ndarray,
    ) -> None:
        self.rows, self.inputs, self.predicted = rows, inputs, predicted
        self.cross, self.innovation = cross, innovation

    @property
    def variance(self) -> np.ndarray:
        """(J, D) the prior's marginal variance of y_d(x_j): the innovation's diagonal (round-off clipped at 0)."""
        n_points = self.predicted.shape[0]
        return np.maximum(np.diagonal(self.innovation).reshape(-1, n_points).T, 0.0)


class Prior:
    """The Gaussian prior of z = [w; e] for fixed knots, and what it predicts at phases.

    The weights' prior is the only block coupling dimensions; the knots' noise is independent
    per dimension. Observing y at phases x_J (:meth:`observation`) needs cov O^T, one product
    of the phases' kernel rows with the weights' covariance; the last few phase sets observed
    are kept, so the "auto" rule and the conditioning solve of the same via-points share one.

    Args:
        design: The rows for the knots.
        knot_sigma: (K, D) standard deviations of the knots (soft elementary via-points).
        weight_mean: (D N,) prior mean of the weights, dimension-major.
        weight_cov: (D N, D N) prior covariance of the weights.
    """

    def __init__(
        self, design: Design, knot_sigma: np.ndarray, weight_mean: np.ndarray, weight_cov: np.ndarray
    ) -> None:
        self.design = design
        n_kernels, n_dims, width = design.basis.n_kernels, design.n_dims, design.width
        self.mean = np.zeros((width, n_dims))  # column d is the prior mean of z_d
        self.mean[:n_kernels] = weight_mean.reshape(n_dims, n_kernels).T
        self._weight_cov = weight_cov
        # (D N D, N): row (d, n, e) holds cov(w_dn, w_en') over n', so that times the kernel rows (N, J)
        # it gives cov(w, y(x_j)) ordered (d, n) x (e, j); a view, no copy
        self._weight_cov_rows = weight_cov.reshape(n_dims * n_kernels * n_dims, n_kernels)
        self._knot_var = np.asarray(knot_sigma, dtype=float).reshape(design.n_knots, n_dims) ** 2
        self._knotted = bool(self._knot_var.any())  # soft knots: their noise enters the observations
        self._observations: LRU[Observation] = LRU(_POINTWISE)
        self._cov: np.ndarray | None = None
        self._blocks: np.ndarray | None = None
        self._factor: np.ndarray | None = None

    @property
    def cov(self) -> np.ndarray:
        """(D (N + K), D (N + K)) covariance of vec(z), dimension-major; built on first use."""
        if self._cov is None:
            design = self.design
            n_kernels, n_dims, width = design.basis.n_kernels, design.n_dims, design.width
            cov = np.zeros((n_dims, width, n_dims, width))
            cov[:, :n_kernels, :, :n_kernels] = self._weight_cov.reshape(n_dims, n_kernels, n_dims, n_kernels)
            knots = n_kernels + np.arange(design.n_knots)
            for d in range(n_dims if design.n_knots else 0):
                cov[d, knots, d, knots] = self._knot_var[:, d]
            self._cov = cov.reshape(n_dims * width, n_dims * width)
        return self._cov

    @property
    def blocks(self) -> np.ndarray:
        """(N + K, D (N + K)): the diagonal blocks of :attr:`cov`, side by side."""
        if self._blocks is None:
            self._blocks = diagonal_blocks(self.cov, self.design.n_dims)
        return self._blocks

    @property
    def factor(self) -> np.ndarray:
        """Low-rank square root of :attr:`cov`, built on first use."""
        if self._factor is None:
            self._factor = gaussian.low_rank_factor(self.cov)
        return self._factor

    def observation(self, x: np.ndarray) -> Observation:
        """The prior observed at the phases x (J,), order 0; the last few phase sets are cached."""
        key = x.tobytes()
        found = self._observations.get(key)
        if found is None:
            earlier = self._observations.get(x[:-1].tobytes()) if x.size > 1 and not self._knotted else None
            last = self._observations.get(x[-1:].tobytes()) if earlier is not None else None
            if earlier is not None and last is not None:  # via-points added one by one
                found = self._extend(earlier, last)
            else:
                found = self._observe(x)
            self._observations.put(key, found)
        return found

    def _extend(self, earlier: Observation, last: Observation) -> Observation:
        """The observation at the phases of ``earlier`` and then ``last``'s one, from those two (hard knots)."""
        n_kernels, n_dims = self.design.basis.n_kernels, self.design.n_dims
        n_points = earlier.rows.shape[0] + 1
        rows = np.concatenate([earlier.rows, last.rows])
        columns = (earlier.cross.reshape(-1, n_dims, n_points - 1), last.cross.reshape(-1, n_dims, 1))
        cross = np.concatenate(columns, axis=2).reshape(earlier.cross.shape[0], n_dims * n_points)
        weights = cross.reshape(n_dims, -1, n_dims * n_points)[:, :n_kernels]
        innovation = np.matmul(rows[:, :n_kernels], weights)  # (D, J, D J), as in _observe
        return Observation(
            rows,
            np.concatenate([earlier.inputs, last.inputs]),
            np.concatenate([earlier.predicted, last.predicted]),
            cross,
            innovation.reshape(n_dims * n_points, -1),
        )

    def _observe(self, x: np.ndarray) -> Observation:
        design = self.design
        n_kernels, n_dims, width = design.basis.n_kernels, design.n_dims, design.width
        n_points = x.size
        stacked = design._compute(x, 0)
        n_joined = n_kernels + design.n_inputs
        c, joined, rows = stacked[:, n_joined:], stacked[:, :n_joined], stacked[:, :width]
        predicted = c + rows @ self.mean
        # cov(w, y(x_j)) = Sigma_w O^T, (d, n) x (e, j): one product with the covariance's rows
        weights = (self._weight_cov_rows @ joined[:, :n_kernels].T).reshape(
            n_dims, n_kernels, n_dims * n_points
        )
        # O cov O^T, rows (d, j): row j of R_J applied to block d of cov O^T
        innovation = np.matmul(rows[:, :n_kernels], weights)  # (D, J, D J)
        cross = np.zeros((n_dims, width, n_dims * n_points))  # cov O^T, (d, w) x (e, j)
        cross[:, :n_kernels] = weights
        if self._knotted:  # the knots' noise: independent per dimension, only on (d, d) blocks
            diagonal = np.arange(n_dims)
            knots = self._knot_var.T[:, :, None] * rows[:, n_kernels:].T  # (D, K, J)
            cross.reshape(n_dims, width, n_dims, n_points)[diagonal, n_kernels:, diagonal] = knots
            innovation.reshape(n_dims, n_points, n_dims, n_points)[diagonal, :, diagonal] += np.matmul(
                rows[:, n_kernels:], knots
            )
        return Observation(
            rows,
            joined[:, n_kernels:],
            predicted,
            cross.reshape(n_dims * width, -1),
            innovation.reshape(n_dims * n_points, -1),
        )


def diagonal_blocks(cov: np.ndarray, n_dims: int) -> np.ndarray:
    """(W, D W): the D diagonal (W, W) blocks of a dimension-major (D W, D W) covariance, side by side."""
    width = cov.shape[0] // n_dims
    diagonal = np.arange(n_dims)
    blocks = cov.reshape(n_dims, width, n_dims, width)[diagonal, :, diagonal, :]  # (D, W, W)
    return np.ascontiguousarray(blocks.transpose(1, 0, 2).reshape(width, n_dims * width))


class Frame:
    """The value-independent part of a compiled VMP: the prior and the conditioning phases.

    Args:
        prior: The prior of z for the knots.
        conditioning_x: (J,) phases of the conditioning via-points.
        conditioning_sigma: (J, D) their standard deviations.
    """

    def __init__(self, prior: Prior, conditioning_x: np.ndarray, conditioning_sigma: np.ndarray) -> None:
        self.prior = prior
        self.design = design = prior.design
        self.basis = design.basis
        self.n_knots, self.width, self.layout = design.n_knots, design.width, design.layout
        self.prior_mean = prior.mean
        self.conditioning_x = conditioning_x
        self._cov: np.ndarray | None = None
        self._blocks: np.ndarray | None = None
        self._factor: np.ndarray | None = None
        self._observed: gaussian.Observed | None = None
        if conditioning_x.size:
            self._observation = observation = prior.observation(conditioning_x)
            noise = (np.asarray(conditioning_sigma, dtype=float) ** 2).T.ravel()  # (D J,), dimension-major
            self._observed = gaussian.Observed(observation.cross, observation.innovation, noise)

    @property
    def n_dims(self) -> int:
        return self.design.n_dims

    @property
    def meets_any_targets(self) -> bool:
        """Whether every choice of conditioning targets can be met (no direction without variance)."""
        return self._observed is None or self._observed.full_rank

    @property
    def cov(self) -> np.ndarray:
        """Posterior covariance of vec(z) given the conditioning via-points; built on first use."""
        if self._observed is None:
            return self.prior.cov
        if self._cov is None:
            self._cov = self._observed.posterior_cov(self.prior.cov)
        return self._cov

    @property
    def blocks(self) -> np.ndarray:
        """(N + K, D (N + K)): the diagonal blocks of :attr:`cov` (each dimension's own), side by side."""
        if self._observed is None:
            return self.prior.blocks
        if self._blocks is None:
            self._blocks = diagonal_blocks(self.cov, self.n_dims)
        return self._blocks

    @property
    def factor(self) -> np.ndarray:
        """Low-rank square root of :attr:`cov`, built on first use."""
        if self._observed is None:
            return self.prior.factor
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
        observation = self._observation
        residual = (targets - observation.predicted - observation.inputs @ u).T.ravel()
        shift = self._observed.shift(residual, self._observe_shift)
        return self.prior_mean + shift.reshape(self.n_dims, self.width).T

    def _observe_shift(self, delta: np.ndarray) -> np.ndarray:
        """O delta: the change (D J,) at the conditioning via-points of a change (D W,) of z."""
        return (self._observation.rows @ delta.reshape(self.n_dims, self.width).T).T.ravel()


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
        n_joined = n_kernels + self.u.shape[0]
        # [w mean; u + e mean; I]: the rows [psi - B Q, B, c] times it give the mean in one product
        self._stacked_mean = np.empty((n_joined + frame.n_dims, frame.n_dims))
        self._stacked_mean[:n_kernels] = self.mean_z[:n_kernels]
        self._stacked_mean[n_kernels:n_joined] = self.u
        self._stacked_mean[n_kernels : n_kernels + frame.n_knots] += self.mean_z[n_kernels:]
        self._stacked_mean[n_joined:] = _identity(frame.n_dims)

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
        """(n, D) mean of the r-th phase derivative: [R_r | c_r] @ [joined mean; I], one product."""
        return self.frame.design.stacked(x, order) @ self._stacked_mean

    def elementary_mean(self, x: np.ndarray, order: int = 0) -> np.ndarray:
        """(n, D) h_r(x) of the mean: the elementary trajectory through its virtual via-points.

        h = B u* + c with u* = u + e - Q w (eq. 3.9: the knots' values minus the mean shape
        there); the mean is psi w + h.
        """
        b, c = self.frame.design.elementary.design(x, order)
        n_kernels = self.frame.basis.n_kernels
        virtual = (
            self._stacked_mean[n_kernels : n_kernels + self.u.shape[0]]
            - self.frame.design.q @ self.mean_z[:n_kernels]
        )
        return c + b @ virtual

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
        width, n_dims = rows.shape[1], self.n_dims
        draws = gaussian.sample(self.mean_z.T.ravel(), self.cov, n, rng, self.frame.factor)
        # One product [R | a] (n_x, W + D) @ [z; e_d] (W + D, n D), returned as an (n, n_x, D) view:
        # the offset a rides along as D more columns picked by unit rows, so the large result is
        # written once and never copied or added to.
        stacked = np.empty((width + n_dims, n, n_dims))
        stacked[:width] = draws.reshape(n, n_dims, width).transpose(2, 0, 1)
        stacked[width:] = np.eye(n_dims)[:, None, :]
        flat = np.concatenate([rows, offset], axis=1) @ stacked.reshape(width + n_dims, n * n_dims)
        return flat.reshape(x.size, n, n_dims).transpose(1, 0, 2)
