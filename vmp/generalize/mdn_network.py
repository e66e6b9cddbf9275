"""The torch modules of the Mixture Density Network (thesis sec. 4.3.2, fig. 4.3).

A feature trunk, exchangeable per task, feeds three heads: the mixing coefficients pi(q)
(softmax over K), the means mu_k(q) (K x D) and the diagonal variances Sigma_k(q) (K x D, the
exponential of a clipped output). Two trunks are provided as serialisable specifications:
:class:`DenseTrunk` (the author's default: leaky ReLU, 40 hidden units, 20 features) and
:class:`BranchTrunk` (one branch per obstacle, sec. 4.4.2). Any callable ``n_inputs -> nn.Module``
mapping (m, n_inputs) to (m, n_features) can replace them.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import asdict, dataclass
from typing import Any, NamedTuple

import numpy as np
import torch
from torch import nn

from vmp.exceptions import ConfigError
from vmp.generalize.base import Mixture

#: Builds a feature network for ``n_inputs`` task parameters: (m, n_inputs) -> (m, n_features).
TrunkFactory = Callable[[int], nn.Module]


def _count(name: str, value: object, minimum: int = 1) -> int:
    if not isinstance(value, int) or isinstance(value, bool) or value < minimum:
        raise ConfigError(f"{name} must be an integer >= {minimum}, got {value!r}")
    return value


def _dense(n_inputs: int, hidden: int, features: int) -> nn.Sequential:
    """Linear -> leaky ReLU -> linear -> leaky ReLU: (m, n_inputs) -> (m, features)."""
    return nn.Sequential(
        nn.Linear(n_inputs, hidden), nn.LeakyReLU(), nn.Linear(hidden, features), nn.LeakyReLU()
    )


@dataclass(frozen=True)
class DenseTrunk:
    """A shared leaky-ReLU trunk: one hidden layer, then the feature layer.

    Attributes:
        hidden: Hidden units (the author's code: 40).
        features: Feature size fed to the heads (the author's code: 20).
    """

    hidden: int = 40
    features: int = 20

    def __post_init__(self) -> None:
        _count("hidden", self.hidden)
        _count("features", self.features)

    def __call__(self, n_inputs: int) -> nn.Module:
        return _dense(n_inputs, self.hidden, self.features)

    def to_config(self) -> dict[str, Any]:
        return {"type": "dense", **asdict(self)}


@dataclass(frozen=True)
class BranchTrunk:
    """One small network per object (e.g. per obstacle), outputs concatenated (sec. 4.4.2).

    The query is laid out as ``[object_0 | object_1 | ... | object_{B-1} | context]``: B slices
    of ``branch_inputs`` numbers each, then the context shared by all branches (e.g. start and
    goal). Branch b sees ``[object_b | context]`` and outputs ``features`` numbers; the heads
    see the (m, B * features) concatenation.

    Attributes:
        n_branches: Number of objects B.
        branch_inputs: Numbers per object (2 for an obstacle centre in the plane).
        hidden: Hidden units per branch.
        features: Features per branch.
        shared: One network for all branches (weights shared; objects are interchangeable)
            instead of B separate ones (the thesis's choice).
    """

    n_branches: int
    branch_inputs: int
    hidden: int = 40
    features: int = 20
    shared: bool = False

    def __post_init__(self) -> None:
        for name in ("n_branches", "branch_inputs", "hidden", "features"):
            _count(name, getattr(self, name))

    def __call__(self, n_inputs: int) -> nn.Module:
        n_objects = self.n_branches * self.branch_inputs
        if n_inputs < n_objects:
            raise ConfigError(
                f"BranchTrunk needs at least n_branches * branch_inputs = {n_objects} task "
                f"parameters, got {n_inputs}"
            )
        return _Branches(self, n_inputs - n_objects)

    def to_config(self) -> dict[str, Any]:
        return {"type": "branch", **asdict(self)}


class _Branches(nn.Module):
    def __init__(self, spec: BranchTrunk, n_context: int) -> None:
        super().__init__()
        self.n_branches, self.branch_inputs = spec.n_branches, spec.branch_inputs
        count = 1 if spec.shared else spec.n_branches
        self.nets = nn.ModuleList(
            _dense(spec.branch_inputs + n_context, spec.hidden, spec.features) for _ in range(count)
        )

    def forward(self, q: torch.Tensor) -> torch.Tensor:
        split = self.n_branches * self.branch_inputs
        objects = q[:, :split].reshape(q.shape[0], self.n_branches, self.branch_inputs)  # (m, B, b)
        context = q[:, split:]  # (m, c)
        features = [
            self.nets[b % len(self.nets)](torch.cat([objects[:, b], context], dim=1))
            for b in range(self.n_branches)
        ]
        return torch.cat(features, dim=1)  # (m, B * features)


def trunk_from_config(config: dict[str, Any]) -> DenseTrunk | BranchTrunk:
    """Rebuild a trunk specification written by ``to_config``."""
    kinds: dict[str, type[DenseTrunk] | type[BranchTrunk]] = {"dense": DenseTrunk, "branch": BranchTrunk}
    options = dict(config)
    kind = options.pop("type", None)
    if kind not in kinds:
        raise ConfigError(f"unknown trunk type {kind!r}; known: {sorted(kinds)} (custom trunks need trunk=)")
    return kinds[kind](**options)


class MixtureParameters(NamedTuple):
    """Network output for m queries, in the network's (standardised) units.

    Attributes:
        log_weights: (m, K) log mixing coefficients log pi_k(q).
        means: (m, K, D) component means mu_k(q).
        log_variances: (m, K, D) log diagonal variances, inside the clipping range.
    """

    log_weights: torch.Tensor
    means: torch.Tensor
    log_variances: torch.Tensor


class MixtureDensityNetwork(nn.Module):
    """Trunk plus heads, and the standardisation of queries and weights (as buffers).

    Args:
        trunk: Feature network (m, n_inputs) -> (m, n_features).
        n_inputs: Task parameters per query.
        n_outputs: MP parameters D.
        n_components: Mixture components K.
        mixing_hidden: Hidden units of the mixing head (the author's code: 10-20).
        log_variance_range: (low, high) clip of the log variances, in standardised units.
    """

    q_mean: torch.Tensor  # (n_inputs,) standardised q = (q - q_mean) / q_scale
    q_scale: torch.Tensor  # (n_inputs,)
    w_mean: torch.Tensor  # (D,) standardised w = (w - w_mean) / w_scale
    w_scale: torch.Tensor  # (D,) one common value
    sigma_neg: torch.Tensor  # () sigma_neg of eq. 4.18 in standardised units

    def __init__(
        self,
        trunk: nn.Module,
        n_inputs: int,
        n_outputs: int,
        n_components: int,
        mixing_hidden: int,
        log_variance_range: tuple[float, float],
    ) -> None:
        super().__init__()
        self.trunk = trunk
        with torch.no_grad():
            probe = trunk(torch.zeros(1, n_inputs))
        if probe.ndim != 2:
            raise ConfigError(f"the trunk must output (m, n_features), got shape {tuple(probe.shape)}")
        n_features = int(probe.shape[1])
        self.n_components, self.n_outputs = n_components, n_outputs
        self.low, self.high = log_variance_range
        self.mixing = nn.Sequential(
            nn.Linear(n_features, mixing_hidden), nn.LeakyReLU(), nn.Linear(mixing_hidden, n_components)
        )
        self.mean = nn.Linear(n_features, n_components * n_outputs)
        self.log_variance = nn.Linear(n_features, n_components * n_outputs)
        self.register_buffer("q_mean", torch.zeros(n_inputs))
        self.register_buffer("q_scale", torch.ones(n_inputs))
        self.register_buffer("w_mean", torch.zeros(n_outputs))
        self.register_buffer("w_scale", torch.ones(n_outputs))
        self.register_buffer("sigma_neg", torch.ones(()))

    def forward(self, q: torch.Tensor) -> MixtureParameters:
        """Mixture parameters for standardised queries (m, n_inputs)."""
        features = self.trunk(q)
        shape = (q.shape[0], self.n_components, self.n_outputs)
        log_variances = torch.clamp(self.log_variance(features).reshape(shape), self.low, self.high)
        log_weights = torch.log_softmax(self.mixing(features), dim=1)
        return MixtureParameters(log_weights, self.mean(features).reshape(shape), log_variances)

    def set_standardisation(self, queries: np.ndarray, weights: np.ndarray, sigma_neg: float) -> None:
        """Fit the standardisation to training data and store sigma_neg.

        Queries are z-scored per component (constant ones only centred); weights are centred per
        component and divided by the RMS of all centred weights.

        Args:
            queries: (n, n_inputs) training queries.
            weights: (n, D) training weights.
            sigma_neg: sigma_neg in the units of w.
        """
        q_std = queries.std(axis=0)
        rms = float(np.sqrt(np.mean((weights - weights.mean(axis=0)) ** 2)))
        self.q_mean.copy_(self._tensor(queries.mean(axis=0)))
        self.q_scale.copy_(self._tensor(np.where(q_std > 1e-12, q_std, 1.0)))
        self.w_mean.copy_(self._tensor(weights.mean(axis=0)))
        self.w_scale.fill_(rms if rms > 1e-12 else 1.0)
        self.set_sigma_neg(sigma_neg)

    def set_sigma_neg(self, sigma_neg: float) -> None:
        """Store sigma_neg, given in the units of w."""
        self.sigma_neg.fill_(sigma_neg / float(self.w_scale[0]) ** 2)

    def encode(self, queries: np.ndarray, weights: np.ndarray) -> tuple[torch.Tensor, torch.Tensor]:
        """Standardised tensors of queries (n, n_inputs) and weights (n, D)."""
        q = (self._tensor(queries) - self.q_mean) / self.q_scale
        return q, (self._tensor(weights) - self.w_mean) / self.w_scale

    def mixture(self, queries: np.ndarray) -> Mixture:
        """The mixtures for raw queries (m, n_inputs), in the units of w."""
        with torch.inference_mode():
            out = self((self._tensor(queries) - self.q_mean) / self.q_scale)
            weights = torch.exp(out.log_weights)
            means = out.means * self.w_scale + self.w_mean
            variances = torch.exp(out.log_variances) * self.w_scale**2
        return Mixture(*(t.cpu().double().numpy() for t in (weights, means, variances)))

    def _tensor(self, array: np.ndarray) -> torch.Tensor:
        return torch.as_tensor(array, dtype=torch.float32, device=self.q_mean.device)
