"""Linear-Gaussian algebra shared by the primitives: conditioning and sampling.

A movement primitive here is an affine function of a Gaussian parameter vector z ~ N(mu, S),
so a via-point observed through a linear map O with noise covariance R updates (mu, S) by the
standard Gaussian conditioning of thesis eq. 2.32 / 3.19.
"""

from __future__ import annotations

import numpy as np
import scipy.linalg
import scipy.linalg.lapack

from vmp.exceptions import ViaPointError

# Relative size below which an innovation direction counts as having no variance.
_RANK_TOLERANCE = 1e-12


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
        noise: (m, m) covariance R of eps (zeros for hard constraints).

    Returns:
        Posterior mean (n,) and covariance (n, n).

    Raises:
        ViaPointError: If a hard observation (zero noise) falls in a direction where the prior
            has no variance, so that no parameter vector can meet it.
    """
    cross = cov @ observation.T  # (n, m)
    innovation = observation @ cross + noise  # (m, m)
    innovation = 0.5 * (innovation + innovation.T)
    residual = value - observation @ mean
    scale = max(float(np.max(np.abs(np.diag(innovation)), initial=0.0)), 1e-300)
    eigval, eigvec = np.linalg.eigh(innovation)
    keep = eigval > _RANK_TOLERANCE * scale
    # Components of the residual that no variance can explain make the request infeasible.
    lost = eigvec[:, ~keep].T @ residual
    if lost.size and np.max(np.abs(lost)) > 1e-9 * (1.0 + np.max(np.abs(value), initial=0.0)):
        raise ViaPointError(
            "cannot condition on this via-point: the learned distribution has no variance "
            f"there (residual {np.max(np.abs(lost)):.3g}); insert it through the elementary "
            "trajectory (mode='elementary') or learn from more than one demonstration"
        )
    inv = (eigvec[:, keep] / eigval[keep]) @ eigvec[:, keep].T  # pseudo-inverse (m, m)
    gain = cross @ inv  # (n, m)
    post_mean = mean + gain @ residual
    # Iterative refinement: when the innovation is ill-conditioned (strongly correlated
    # dimensions, little variance left), one pass leaves a round-off residual of order
    # cond(innovation) * eps; each further pass multiplies it by that factor again.
    for _ in range(2):
        post_mean = post_mean + gain @ (value - observation @ post_mean - noise @ (inv @ residual))
    # Joseph form, expanded: (I - K O) cov (I - K O)^T + K R K^T. Unlike cov - K O cov, it stays
    # positive semi-definite, and its round-off at the observations is of second order in the
    # error of K, which matters when the innovation is ill-conditioned.
    spread = gain @ cross.T  # (n, n)
    post_cov = cov - spread - spread.T + gain @ innovation @ gain.T
    post_cov = 0.5 * (post_cov + post_cov.T)
    return post_mean, post_cov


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
