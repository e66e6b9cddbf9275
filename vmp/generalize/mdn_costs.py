"""The MDN's cost functions (thesis eq. 4.13-4.19) and the rolling buffer of failures.

All costs take the network's output in its standardised units and return scalars:

- :func:`negative_log_likelihood`: eq. 4.13 divided by M (a mean over the training pairs, so
  the weights of the other costs do not depend on the number of demonstrations).
- :func:`model_entropy_cost`: eq. 4.15-4.16 plus log K, i.e. log K + sum_k p_k log p_k with
  p_k the mean of pi_k over the training queries; >= 0, and 0 exactly when the p_k are uniform.
- :func:`failure_cost`: eq. 4.18 divided by M* and without its constant -D/2 log(2 pi sigma_neg),
  optionally with the squared distance capped (see there).
"""

from __future__ import annotations

import math

import numpy as np
import torch

from vmp.exceptions import ShapeError
from vmp.generalize.base import Mixture
from vmp.generalize.generation import SuccessCheck
from vmp.generalize.mdn_network import MixtureParameters

_TINY = 1e-30


def component_log_densities(params: MixtureParameters, w: torch.Tensor) -> torch.Tensor:
    """(m, K) log N(w_i | mu_k(q_i), diag Sigma_k(q_i)) (eq. 4.14) for targets w (m, D)."""
    residual = w[:, None, :] - params.means  # (m, K, D)
    inverse = torch.exp(-params.log_variances)
    quadratic = (residual**2 * inverse).sum(dim=2)  # (m, K)
    log_det = params.log_variances.sum(dim=2)
    return -0.5 * (quadratic + log_det + w.shape[1] * math.log(2 * math.pi))


def negative_log_likelihood(params: MixtureParameters, w: torch.Tensor) -> torch.Tensor:
    """Mean over the m pairs of -log sum_k pi_k N(w_i | mu_k, Sigma_k) (eq. 4.13 / M)."""
    joint = params.log_weights + component_log_densities(params, w)  # (m, K)
    return -torch.logsumexp(joint, dim=1).mean()


def model_entropy_cost(log_weights: torch.Tensor) -> torch.Tensor:
    """log K + sum_k p_k log p_k with p_k = mean_i pi_k(q_i) (eq. 4.15-4.16, shifted to >= 0).

    Args:
        log_weights: (m, K) log mixing coefficients at the m training queries.
    """
    p = torch.exp(log_weights).mean(dim=0)  # (K,)
    # p log p with log clamped: 0 at p = 0 like xlogy, but with a finite gradient there
    return math.log(log_weights.shape[1]) + (p * torch.log(p.clamp_min(_TINY))).sum()


def failure_cost(
    params: MixtureParameters,
    failures: torch.Tensor,
    sigma_neg: torch.Tensor,
    max_squared_distance: float | None,
) -> torch.Tensor:
    """Mean over the M* buffered failures of log sum_k pi_k(q_i) exp(-d_ik^2 / (2 sigma_neg)).

    This is eq. 4.18 (divided by M*, up to the constant -D/2 log(2 pi sigma_neg)), with
    d_ik = ||w*_i - mu_k(q_i)||. Minimising it moves each mean away from the failures produced
    at its query and shifts pi towards the components that are farther from them.

    Eq. 4.18 is unbounded below: its pull grows linearly with the distance (gradient d / sigma_neg),
    so a failure the mean has already left keeps pushing it further. ``max_squared_distance``
    caps d^2 (in the units of w), so a failure only acts on means within that radius.

    Args:
        params: Network output at the M* failures' queries.
        failures: (M*, D) failed MP parameters w*_i, standardised like the training targets.
        sigma_neg: Scalar isotropic variance of Sigma_neg = sigma_neg I.
        max_squared_distance: Cap of d^2, or None for eq. 4.18 as printed.
    """
    squared = ((failures[:, None, :] - params.means) ** 2).sum(dim=2)  # (M*, K)
    if max_squared_distance is not None:
        squared = torch.clamp(squared, max=max_squared_distance)
    return torch.logsumexp(params.log_weights - 0.5 * squared / sigma_neg, dim=1).mean()


class FailureBuffer:
    """The most recent ``capacity`` failures (query, MP parameters); the oldest drop out first.

    Args:
        capacity: M*, the buffer size (the thesis: 3000).
        n_inputs: Task parameters per query.
        n_outputs: MP parameters D.
        device: Where the failures are kept (the network's device).
    """

    def __init__(
        self, capacity: int, n_inputs: int, n_outputs: int, device: torch.device | str = "cpu"
    ) -> None:
        self.capacity = capacity
        self.queries = torch.zeros(0, n_inputs, device=device)
        self.weights = torch.zeros(0, n_outputs, device=device)

    def __len__(self) -> int:
        return int(self.queries.shape[0])

    def add(self, queries: torch.Tensor, weights: torch.Tensor) -> None:
        """Append failures, queries (n, n_inputs) and weights (n, D), keeping the newest."""
        self.queries = torch.cat([self.queries, queries])[-self.capacity :]
        self.weights = torch.cat([self.weights, weights])[-self.capacity :]


def failed_candidates(
    mixture: Mixture, queries: np.ndarray, check: SuccessCheck, n_samples: int, rng: np.random.Generator
) -> tuple[np.ndarray, np.ndarray, float]:
    """Check the most probable weights and ``n_samples`` draws per query; return the failures.

    Args:
        mixture: The network's mixtures at the evaluation queries, in the units of w.
        queries: (m, n_inputs) evaluation queries.
        check: The task's batched success check.
        n_samples: Draws per query besides the most probable weights (>= 0).
        rng: Generator of the draws.

    Returns:
        Failed queries (f, n_inputs), their failed weights (f, D), and the share of queries
        whose most probable weights succeeded.
    """
    candidates_q, candidates_w = [queries], [mixture.most_probable()]
    if n_samples > 0:
        draws = mixture.sample(n_samples, rng)  # (m, S, D)
        candidates_q.append(np.repeat(queries, n_samples, axis=0))
        candidates_w.append(draws.reshape(-1, draws.shape[2]))
    q, w = np.concatenate(candidates_q), np.concatenate(candidates_w)
    passed = np.asarray(check(q, w), dtype=bool)
    if passed.shape != (q.shape[0],):
        raise ShapeError(f"success_check must return ({q.shape[0]},) booleans, got shape {passed.shape}")
    return q[~passed], w[~passed], float(passed[: queries.shape[0]].mean())
