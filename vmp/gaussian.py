"""Linear-Gaussian algebra shared by the primitives: conditioning and sampling.

A movement primitive here is an affine function of a Gaussian parameter vector z ~ N(mu, S),
so a via-point observed through a linear map O with noise covariance R updates (mu, S) by the
standard Gaussian conditioning of thesis eq. 2.32 / 3.19.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
import scipy.linalg
import scipy.linalg.lapack

from vmp.exceptions import ShapeError, ViaPointError

# Relative size below which an innovation direction counts as having no variance.
_RANK_TOLERANCE = 1e-12
# Reciprocal condition number above which the innovation is factorised by Cholesky; below it,
# the eigendecomposition finds the directions without variance (with _RANK_TOLERANCE).
_CHOLESKY_RCOND = 1e-9
# Above this reciprocal condition number one solve leaves a relative round-off below 1e-11.
_UNREFINED_RCOND = 1e-4


class Observed:
    """Conditioning of z ~ N(mean, cov) on ``O z + eps = value`` for one fixed O and noise.

    The gain and the posterior covariance do not depend on the observed value, so a frame
    whose via-points move but keep their phases reuses one factorisation of the innovation
    for every new value (:meth:`shift`).

    Args:
        cross: (n, m) cross covariance cov @ O.T.
        innovation: (m, m) O @ cov @ O.T, without the noise (read, never written).
        noise: (m,) variances of the independent noise eps (zeros for hard constraints).
    """

    def __init__(self, cross: np.ndarray, innovation: np.ndarray, noise: np.ndarray) -> None:
        if noise.shape != innovation.shape[:1]:
            raise ShapeError(
                f"noise must be the {innovation.shape[:1]} variances of the observations, got shape {noise.shape}"
            )
        self.cross = cross
        self.noise = noise
        self.innovation = innovation + np.diag(noise) if noise.any() else innovation  # hard: nothing to add
        self._cholesky: np.ndarray | None = None
        self._inverse: np.ndarray | None = None  # pseudo-inverse, when the innovation is near singular
        self._null: np.ndarray | None = None  # (m, m - rank) directions without variance
        self._gain: np.ndarray | None = None
        self._refinements = 2
        self._shifted = False
        if self.innovation.size:
            factor, info = scipy.linalg.lapack.dpotrf(self.innovation, lower=1, clean=1)
            if info == 0:
                norm = scipy.linalg.lapack.dlange("1", self.innovation)
                rcond, info = scipy.linalg.lapack.dpocon(factor, norm, uplo="L")
                if info == 0 and rcond > _CHOLESKY_RCOND:
                    self._cholesky = factor
                    self._refinements = 0 if rcond > _UNREFINED_RCOND else 2
        if self._cholesky is None:
            self._pseudo_inverse()

    def _pseudo_inverse(self) -> None:
        scale = max(float(np.max(np.abs(np.diag(self.innovation)), initial=0.0)), 1e-300)
        eigval, eigvec = np.linalg.eigh(self.innovation)
        keep = eigval > _RANK_TOLERANCE * scale
        self._null = eigvec[:, ~keep]
        self._inverse = (eigvec[:, keep] / eigval[keep]) @ eigvec[:, keep].T

    @property
    def full_rank(self) -> bool:
        """Whether the innovation has variance in every direction, so that every value can be observed."""
        return self._cholesky is not None or (self._null is not None and not self._null.size)

    def solve(self, residual: np.ndarray) -> np.ndarray:
        """S^+ residual for the innovation S, (m,) or (m, k)."""
        if self._cholesky is not None:
            return scipy.linalg.lapack.dpotrs(self._cholesky, residual, lower=1)[0]
        assert self._inverse is not None
        return self._inverse @ residual

    @property
    def gain(self) -> np.ndarray:
        """(n, m) Kalman gain cov O^T S^+."""
        if self._gain is None:
            self._gain = self.solve(np.ascontiguousarray(self.cross.T)).T
        return self._gain

    def shift(self, residual: np.ndarray, observe: Callable[[np.ndarray], np.ndarray]) -> np.ndarray:
        """(n,) change of the mean for the residual ``value - O mean`` (m,).

        Args:
            residual: The observed value minus the prior's prediction of it.
            observe: The map d -> O d, (n,) -> (m,).

        Raises:
            ViaPointError: A hard observation falls in a direction where the prior has no
                variance, so that no parameter vector can meet it.
        """
        if self._null is not None and self._null.size:
            lost = self._null.T @ residual
            scale = 1.0 + float(np.max(np.abs(residual), initial=0.0))
            if np.max(np.abs(lost)) > 1e-9 * scale:
                raise ViaPointError(
                    "cannot condition on this via-point: the learned distribution has no variance "
                    f"there (residual {np.max(np.abs(lost)):.3g}); insert it through the elementary "
                    "trajectory (mode='elementary') or learn from more than one demonstration"
                )
        if not self._refinements:  # the gain once a second value comes (a drag), else one solve
            if self._gain is None and not self._shifted:
                self._shifted = True
                return self.cross @ self.solve(residual)
            return self.gain @ residual
        weights = self.solve(residual)
        delta = self.cross @ weights
        # Iterative refinement: when the innovation is ill-conditioned (strongly correlated
        # dimensions, little variance left), one pass leaves a round-off residual of order
        # cond(innovation) * eps; each further pass multiplies it by that factor again. The
        # exact solution observes value - R S^+ residual. Well-conditioned ones need no pass.
        expected = residual - self.noise * weights
        for _ in range(self._refinements):
            delta += self.cross @ self.solve(expected - observe(delta))
        return delta

    def posterior_cov(self, cov: np.ndarray) -> np.ndarray:
        """(n, n) posterior covariance of the prior ``cov`` this observation was built from.

        Joseph form, expanded: (I - K O) cov (I - K O)^T + K R K^T. Unlike cov - K O cov, it
        stays positive semi-definite, and its round-off at the observations is of second order
        in the error of K, which matters when the innovation is ill-conditioned.
        """
        gain = self.gain
        spread = gain @ self.cross.T  # (n, n)
        post = cov - spread - spread.T + gain @ self.innovation @ gain.T
        return 0.5 * (post + post.T)


def condition(
    mean: np.ndarray,
    cov: np.ndarray,
    observation: np.ndarray,
    value: np.ndarray,
    noise: np.ndarray,
) -> tuple[np.ndarray, np.ndarray]:
    """Condition z ~ N(mean, cov) on observing ``observation @ z + eps = value``.

    Args:
        mean: (n,) prior mean.
        cov: (n, n) prior covariance.
        observation: (m, n) observation matrix O.
        value: (m,) observed values.
        noise: (m,) variances of the independent noise eps (zeros for hard constraints).

    Returns:
        Posterior mean (n,) and covariance (n, n).

    Raises:
        ViaPointError: If a hard observation (zero noise) falls in a direction where the prior
            has no variance, so that no parameter vector can meet it.
    """
    posterior_mean, observed = condition_mean(mean, cov, observation, value, noise)
    return posterior_mean, observed.posterior_cov(cov)


def condition_mean(
    mean: np.ndarray,
    cov: np.ndarray,
    observation: np.ndarray,
    value: np.ndarray,
    noise: np.ndarray,
) -> tuple[np.ndarray, Observed]:
    """:func:`condition`'s posterior mean (n,), and the :class:`Observed` whose
    ``posterior_cov(cov)`` gives its covariance when one is needed (a mean needs none)."""
    cross = cov @ observation.T  # (n, m)
    observed = Observed(cross, observation @ cross, noise)
    shift = observed.shift(value - observation @ mean, lambda delta: observation @ delta)
    return mean + shift, observed


def sqrt_psd(cov: np.ndarray) -> np.ndarray:
    """Return a factor L with L @ L.T == cov for a symmetric positive semi-definite ``cov``.

    Uses LAPACK's pivoted Cholesky (``dpstrf``), which stops at the numerical rank: a
    coordinate with exactly zero variance gets an exactly zero row, so samples meet hard
    constraints exactly (a single demonstration gives cov = 0).
    """
    if not np.any(cov):
        return np.zeros_like(cov)
    factor, pivots, rank, info = scipy.linalg.lapack.dpstrf(0.5 * (cov + cov.T), lower=1, tol=-1.0)
    if info < 0:
        raise ValueError(f"dpstrf rejected argument {-info}")
    lower = np.tril(factor)
    lower[:, rank:] = 0.0
    result = np.empty_like(lower)
    result[pivots - 1] = lower  # undo the symmetric pivoting: cov = P L L^T P^T
    return result


def low_rank_factor(cov: np.ndarray) -> np.ndarray:
    """(n, rank) factor F with F @ F.T == cov, dropping the zero columns of :func:`sqrt_psd`."""
    factor = sqrt_psd(cov)
    rank = int(np.count_nonzero(np.any(factor, axis=0)))  # dpstrf leaves trailing zero columns
    return np.ascontiguousarray(factor[:, :rank])


def sample(
    mean: np.ndarray, cov: np.ndarray, n: int, rng: np.random.Generator, factor: np.ndarray | None = None
) -> np.ndarray:
    """Draw ``n`` samples of N(mean, cov) with the generator ``rng``.

    Args:
        mean: (d,) mean.
        cov: (d, d) covariance.
        n: Number of samples.
        rng: Random generator.
        factor: Optional precomputed :func:`low_rank_factor` of ``cov``.

    Returns:
        (n, d) samples.
    """
    factor = low_rank_factor(cov) if factor is None else factor
    return mean[None, :] + rng.standard_normal((n, factor.shape[1])) @ factor.T
