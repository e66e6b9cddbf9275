"""The MDN's cost functions (thesis eq. 4.13-4.19) and the rolling buffer of failures.

All costs take the network's output in its standardised units and return scalars:

- :func:`negative_log_likelihood`: eq. 4.13 divided by M (a mean over the training pairs, so
  the weights of the other costs do not depend on the number of demonstrations).
- :func:`model_entropy_cost`: eq. 4.15-4.16 plus log K, i.e. log K + sum_k p_k log p_k with
  p_k the mean of pi_k over the training queries; >= 0, and 0 exactly when the p_k are uniform.
- :func:`failure_cost`: eq. 4.18 summed over the M* failures, as printed or in a bounded form
  acting on the mixing coefficients only (see there). The MDN divides it by M, like the NLL, so
  eq. 4.19's weights keep the ratio of its two sums.
"""

from __future__ import annotations

import math

import numpy as np
import torch

from vmp.exceptions import ConfigError, ShapeError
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


FAILURE_FORMS = ("probability", "log")


def failure_cost(
    params: MixtureParameters,
    failures: torch.Tensor,
    sigma_neg: torch.Tensor,
    *,
    form: str = "probability",
    moves_means: bool = False,
    max_squared_distance: float | None = None,
) -> torch.Tensor:
    """Sum over the M* buffered failures of the failure cost of eq. 4.18.

    With d_ik = ||w*_i - mu_k(q_i)|| and g_ik = pi_k(q_i) exp(-d_ik^2 / (2 sigma_neg)):

    - ``form="log"``: sum_i log sum_k g_ik, eq. 4.18 as printed (without its constant
      -D/2 log(2 pi sigma_neg)). It is unbounded below: its pull on a mean grows linearly with
      the distance (gradient d / sigma_neg), and it keeps pushing pi towards the farthest
      component even when every component is far from the failure.
      ``max_squared_distance`` caps d^2 (in the units of w) so that far failures stop acting.
    - ``form="probability"`` (default): sum_i sum_k g_ik, the (unnormalised) density of the
      failure under the mixture. It has the same minimisers near a failure and is bounded
      (0 <= g_ik <= 1), so a failure no component is near any more stops acting.

    With ``moves_means=False`` (default) d_ik is held constant, so the cost acts on the mixing
    coefficients only: at the failures' queries it lowers pi of the components that produced a
    failure. With ``moves_means=True`` it also pushes each mean away from the failures at its
    query (the thesis's reading); on random obstacles that lowered the success rate (see
    :class:`vmp.generalize.mdn.MDN`).

    Args:
        params: Network output at the M* failures' queries.
        failures: (M*, D) failed MP parameters w*_i, standardised like the training targets.
        sigma_neg: Scalar isotropic variance of Sigma_neg = sigma_neg I.
        form: "probability" or "log".
        moves_means: Let the cost's gradient reach the means.
        max_squared_distance: Cap of d^2 for the log form, or None for eq. 4.18 as printed.
    """
    if form not in FAILURE_FORMS:
        raise ConfigError(f"failure form must be one of {list(FAILURE_FORMS)}, got {form!r}")
    squared = ((failures[:, None, :] - params.means) ** 2).sum(dim=2)  # (M*, K)
    if not moves_means:
        squared = squared.detach()
    if form == "log" and max_squared_distance is not None:
        squared = torch.clamp(squared, max=max_squared_distance)
    log_g = params.log_weights - 0.5 * squared / sigma_neg  # (M*, K)
    if form == "log":
        return torch.logsumexp(log_g, dim=1).sum()
    return torch.exp(log_g).sum()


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
    """Check every component's mean and ``n_samples`` draws per query; return the failures.

    Args:
        mixture: The network's mixtures at the evaluation queries, in the units of w.
        queries: (m, n_inputs) evaluation queries.
        check: The task's batched success check.
        n_samples: Draws per query besides the K component means (>= 0).
        rng: Generator of the draws and of the failures' order.

    Returns:
        Failed queries (f, n_inputs) and their failed weights (f, D), in random order (so a
        buffer that keeps only the newest does not favour one component), and the share of
        queries whose most probable weights succeeded.
    """
    m, n_components, _ = mixture.means.shape
    candidates_q = [np.tile(queries, (n_components, 1))]
    candidates_w = [mixture.means.transpose(1, 0, 2).reshape(m * n_components, -1)]  # component-major
    if n_samples > 0:
        draws = mixture.sample(n_samples, rng)  # (m, S, D)
        candidates_q.append(np.repeat(queries, n_samples, axis=0))
        candidates_w.append(draws.reshape(-1, draws.shape[2]))
    q, w = np.concatenate(candidates_q), np.concatenate(candidates_w)
    passed = np.asarray(check(q, w), dtype=bool)
    if passed.shape != (q.shape[0],):
        raise ShapeError(f"success_check must return ({q.shape[0]},) booleans, got shape {passed.shape}")
    best = np.argmax(mixture.weights, axis=1)  # the most probable mean of query i is row best_i * m + i
    mode_passed = passed[best * m + np.arange(m)]
    failed = rng.permutation(np.flatnonzero(~passed))
    return q[failed], w[failed], float(mode_passed.mean())
