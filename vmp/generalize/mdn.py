"""Mixture Density Network from task parameters to MP weights (thesis sec. 4.3).

p(w | q) = sum_k pi_k(q) N(w | mu_k(q), diag Sigma_k(q)) (eq. 4.12), trained full-batch with
Adam on l = l_NLL + w_model l_model + w_neg l_neg (eq. 4.19; costs in
:mod:`vmp.generalize.mdn_costs`, networks in :mod:`vmp.generalize.mdn_network`).

The failure cost is active only when :meth:`MDN.fit` receives ``success_check`` and
``eval_queries``: every ``failure_every`` steps each component's mean (and ``failure_samples``
draws) for the evaluation queries are checked, and the failed ones enter a rolling buffer of the
most recent ``failure_buffer`` failures. The NLL and the failure cost are both sums over pairs in
the thesis (eq. 4.13, 4.18); both are divided by the number of demonstrations M here, so
w_neg = 1 keeps the thesis's ratio of the two.

By default the failure cost acts on the mixing coefficients only, in a bounded form
(:func:`~vmp.generalize.mdn_costs.failure_cost`): at the evaluation queries, components whose
means failed lose weight to those that did not, which is the thesis's "adjust the mixing
coefficients output to select the mode which has the highest chance" (sec. 4.4.2). On random
obstacles (``vmp-studio experiment failure-ablation``: 4 training sets of 100 demonstrations)
the most probable mode solved 0.53 of the held-out tasks without the failure cost, 0.70 with
the default, 0.60 when the bounded cost also pushes the means, 0.05 with eq. 4.18 capped at
3 sigma_neg and 0 with eq. 4.18 as printed (its push on the means has no bound).
``failure_form="log", failure_moves_means=True`` selects eq. 4.18.

Standardisation (default on): queries are z-scored per task parameter (they mix units, e.g.
positions and angles); weights are centred per component and divided by one common scale (the
RMS of the centred weights), so their relative sizes - and so the isotropic Sigma_neg - are kept
and near-constant components are not blown up. The author's code used none (it scaled the
hit-ball weights by 100); standardising makes one learning rate fit all tasks. In raw units
the NLL-only MDN of ``vmp-studio experiment one-obstacle`` collapses onto one component (the
thesis's model collapse); standardised, it does not.

Example:
    >>> mdn = MDN(n_steps=3000, seed=0).fit(Q, W, success_check=check, eval_queries=Q_eval)
    >>> w = mdn.most_probable(q)           # (n_outputs,)
    >>> draws = mdn.sample(q, 10, rng=0)   # (10, n_outputs)
"""

from __future__ import annotations

import json
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt
import torch

from vmp._validate import finite_array, positive
from vmp.exceptions import ConfigError, NotFittedError, SerializationError, ShapeError
from vmp.generalize.base import Generalizer, Mixture
from vmp.generalize.generation import SuccessCheck
from vmp.generalize.mdn_costs import (
    FAILURE_FORMS,
    FailureBuffer,
    failed_candidates,
    failure_cost,
    model_entropy_cost,
    negative_log_likelihood,
)
from vmp.generalize.mdn_network import (
    BranchTrunk,
    DenseTrunk,
    MixtureDensityNetwork,
    TrunkFactory,
    trunk_from_config,
)

DEVICES = ("cpu", "cuda")


@dataclass
class MDNHistory:
    """Training record, sampled every ``history_every`` steps (costs as in eq. 4.19).

    Attributes:
        steps: Step indices (0-based) of the samples.
        total: Weighted total cost l.
        nll: l_NLL, mean negative log-likelihood per pair, in standardised units.
        entropy: l_model = log K + sum_k p_k log p_k (>= 0; 0 = balanced components).
        failure: l_neg / M, before its weight (0 while the buffer is empty or the cost is off).
        eval_steps: Steps at which the evaluation set was checked.
        eval_success: Share of evaluation queries whose most probable weights succeeded.
        buffer_size: Failures in the buffer after each evaluation.
    """

    steps: list[int] = field(default_factory=list)
    total: list[float] = field(default_factory=list)
    nll: list[float] = field(default_factory=list)
    entropy: list[float] = field(default_factory=list)
    failure: list[float] = field(default_factory=list)
    eval_steps: list[int] = field(default_factory=list)
    eval_success: list[float] = field(default_factory=list)
    buffer_size: list[int] = field(default_factory=list)

    def record(self, step: int, *costs: torch.Tensor) -> None:
        """Append one sample: the step and the total, NLL, entropy and failure costs."""
        self.steps.append(step)
        for values, cost in zip((self.total, self.nll, self.entropy, self.failure), costs, strict=True):
            values.append(float(cost.detach()))


class MDN(Generalizer):
    """Mixture Density Network generalizer (K Gaussians with diagonal covariances).

    Args:
        n_components: K >= 1 (the thesis: 3).
        trunk: Feature network: a :class:`DenseTrunk` (default ``DenseTrunk(40, 20)``), a
            :class:`BranchTrunk`, or any callable ``n_inputs -> torch.nn.Module`` mapping
            (m, n_inputs) to (m, n_features) (then save works and load needs ``trunk=``).
        mixing_hidden: Hidden units of the mixing-coefficient head.
        entropy_weight: w_model of eq. 4.17 (the thesis: 50; 0 = the original NLL-only MDN).
        failure_weight: w_neg of eq. 4.19 (the thesis: 1); used only with a success check.
        failure_buffer: M*, failures kept (the thesis: the 3000 most recent).
        failure_every: Training steps between evaluations (the thesis: 100 in sec. 4.4.2).
        failure_samples: Draws per evaluation query checked besides the K component means.
        failure_form: "probability" (bounded, default) or "log" (eq. 4.18 as printed); see
            :func:`vmp.generalize.mdn_costs.failure_cost`.
        failure_moves_means: Let the failure cost push the means too, not only re-weight the
            components.
        failure_sigma: sigma_neg in the units of w; None = the thesis's rule, the smallest
            variance among the MP parameter components of the training weights.
        failure_radius: For the log form: RMS distance per MP parameter, in units of
            sqrt(sigma_neg), beyond which a failure stops acting (caps d^2 at
            D * radius^2 * sigma_neg); None = eq. 4.18 as printed.
        learning_rate: Adam step size (> 0).
        n_steps: Full-batch training steps (>= 1).
        log_variance_range: (low, high) clip of the log variances in standardised units.
        standardize: Standardise queries and weights (see the module docstring).
        seed: Seed of the initial weights (torch) and of the evaluation draws (numpy).
        device: "cpu" or "cuda" (must be available); predictions return numpy on the CPU.
        history_every: Steps between samples of :attr:`history`.
    """

    kind = "mdn"

    def __init__(
        self,
        n_components: int = 3,
        trunk: DenseTrunk | BranchTrunk | TrunkFactory | None = None,
        *,
        mixing_hidden: int = 20,
        entropy_weight: float = 50.0,
        failure_weight: float = 1.0,
        failure_buffer: int = 3000,
        failure_every: int = 100,
        failure_samples: int = 0,
        failure_sigma: float | None = None,
        failure_form: str = "probability",
        failure_moves_means: bool = False,
        failure_radius: float | None = 3.0,
        learning_rate: float = 1e-3,
        n_steps: int = 3000,
        log_variance_range: tuple[float, float] = (-12.0, 4.0),
        standardize: bool = True,
        seed: int = 0,
        device: str = "cpu",
        history_every: int = 10,
    ) -> None:
        super().__init__()
        for name, value, minimum in (
            ("n_components", n_components, 1),
            ("mixing_hidden", mixing_hidden, 1),
            ("failure_buffer", failure_buffer, 1),
            ("failure_every", failure_every, 1),
            ("failure_samples", failure_samples, 0),
            ("n_steps", n_steps, 1),
            ("seed", seed, 0),
            ("history_every", history_every, 1),
        ):
            if not isinstance(value, (int, np.integer)) or isinstance(value, bool) or value < minimum:
                raise ConfigError(f"{name} must be an integer >= {minimum}, got {value!r}")
        self.n_components, self.mixing_hidden = int(n_components), int(mixing_hidden)
        self.trunk = DenseTrunk() if trunk is None else trunk
        if not callable(self.trunk):
            raise ConfigError(f"trunk must be a DenseTrunk, BranchTrunk or callable, got {trunk!r}")
        self.entropy_weight = positive("entropy_weight", entropy_weight, allow_zero=True)
        self.failure_weight = positive("failure_weight", failure_weight, allow_zero=True)
        self.failure_buffer, self.failure_every = int(failure_buffer), int(failure_every)
        self.failure_samples = int(failure_samples)
        self.failure_sigma = None if failure_sigma is None else positive("failure_sigma", failure_sigma)
        if failure_form not in FAILURE_FORMS:
            raise ConfigError(f"failure_form must be one of {list(FAILURE_FORMS)}, got {failure_form!r}")
        self.failure_form, self.failure_moves_means = failure_form, bool(failure_moves_means)
        self.failure_radius = None if failure_radius is None else positive("failure_radius", failure_radius)
        self.learning_rate = positive("learning_rate", learning_rate)
        self.n_steps, self.seed, self.history_every = int(n_steps), int(seed), int(history_every)
        low, high = (float(v) for v in log_variance_range)
        if not (np.isfinite(low) and np.isfinite(high) and low < high):
            raise ConfigError(
                f"log_variance_range must be finite (low, high), low < high, got {log_variance_range!r}"
            )
        self.log_variance_range = (low, high)
        self.standardize = bool(standardize)
        if device not in DEVICES:
            raise ConfigError(f"device must be one of {list(DEVICES)}, got {device!r}")
        if device == "cuda" and not torch.cuda.is_available():
            raise ConfigError("device 'cuda' was asked for but torch.cuda.is_available() is False")
        self.device = torch.device(device)
        #: Optional ``callback(steps_done, n_steps)`` called with the history during fit().
        self.on_progress: Callable[[int, int], None] | None = None
        self.network: MixtureDensityNetwork | None = None
        self.history = MDNHistory()
        self._failure_setup: tuple[SuccessCheck, npt.ArrayLike] | None = None

    # ---------------------------------------------------------------- public API
    def fit(
        self,
        queries: npt.ArrayLike,
        weights: npt.ArrayLike,
        *,
        success_check: SuccessCheck | None = None,
        eval_queries: npt.ArrayLike | None = None,
    ) -> MDN:
        """Train on queries (n, n_inputs) and MP weights (n, n_outputs); returns self.

        Args:
            queries: (n, n_inputs) task parameters of the demonstrations.
            weights: (n, n_outputs) their MP weights.
            success_check: The task's batched check (queries (m, n_inputs), weights
                (m, n_outputs)) -> (m,) bool, called in the original units; with
                ``eval_queries`` it switches the failure cost on.
            eval_queries: (m_eval, n_inputs) evaluation queries for the failure buffer.

        Raises:
            ConfigError: Only one of ``success_check`` / ``eval_queries``, or failure_weight 0.
        """
        if (success_check is None) != (eval_queries is None):
            raise ConfigError("the failure cost needs both success_check and eval_queries, or neither")
        if success_check is not None and self.failure_weight == 0:
            raise ConfigError(
                "failure_weight is 0, so success_check would be ignored; set failure_weight > 0"
            )
        if success_check is not None and eval_queries is not None:
            self._failure_setup = (success_check, eval_queries)
        try:
            super().fit(queries, weights)
        finally:
            self._failure_setup = None
        return self

    @property
    def sigma_neg(self) -> float:
        """sigma_neg of eq. 4.18 in the units of w (after fit)."""
        network = self._fitted()
        return float(network.sigma_neg * network.w_scale[0] ** 2)

    @classmethod
    def load(cls, directory: str | Path, trunk: TrunkFactory | None = None) -> MDN:
        """Read an MDN written by :meth:`save`; ``trunk`` rebuilds a custom (non-spec) trunk."""
        path = Path(directory)
        try:
            config = json.loads((path / "config.json").read_text())
        except (OSError, ValueError) as error:
            raise SerializationError(f"cannot read {path / 'config.json'}: {error}") from error
        if config.get("kind") != cls.kind:
            raise SerializationError(f"{path} holds a {config.get('kind')!r} model, not an MDN")
        options = {k: v for k, v in config.items() if k not in ("kind", "n_inputs", "n_outputs")}
        if options["trunk"]["type"] == "custom":
            if trunk is None:
                raise SerializationError(f"{path} was saved with a custom trunk; pass trunk= to MDN.load")
            options["trunk"] = trunk
        model = cls.from_config(options)
        model.n_inputs, model.n_outputs = config["n_inputs"], config["n_outputs"]
        model._load_state(path)
        return model

    # ---------------------------------------------------------------- Generalizer hooks
    @classmethod
    def from_config(cls, config: dict[str, Any]) -> MDN:
        options = dict(config)
        spec = options.get("trunk")
        if isinstance(spec, dict):
            if spec.get("type") == "custom":
                raise SerializationError(
                    "this MDN was saved with a custom trunk; load it with MDN.load(trunk=)"
                )
            options["trunk"] = trunk_from_config(spec)
        if "log_variance_range" in options:
            options["log_variance_range"] = tuple(options["log_variance_range"])
        return cls(**options)

    def _config(self) -> dict[str, Any]:
        spec = self.trunk
        trunk = spec.to_config() if isinstance(spec, (DenseTrunk, BranchTrunk)) else {"type": "custom"}
        return {
            "n_components": self.n_components,
            "trunk": trunk,
            "mixing_hidden": self.mixing_hidden,
            "entropy_weight": self.entropy_weight,
            "failure_weight": self.failure_weight,
            "failure_buffer": self.failure_buffer,
            "failure_every": self.failure_every,
            "failure_samples": self.failure_samples,
            "failure_sigma": self.failure_sigma,
            "failure_form": self.failure_form,
            "failure_moves_means": self.failure_moves_means,
            "failure_radius": self.failure_radius,
            "learning_rate": self.learning_rate,
            "n_steps": self.n_steps,
            "log_variance_range": list(self.log_variance_range),
            "standardize": self.standardize,
            "seed": self.seed,
            "history_every": self.history_every,
        }

    def _fit(self, queries: np.ndarray, weights: np.ndarray) -> None:
        evaluation = None if self._failure_setup is None else self._evaluation(queries.shape[1])
        network = self._build()
        sigma = float(weights.var(axis=0).min()) if self.failure_sigma is None else self.failure_sigma
        if evaluation is not None and sigma <= 0:
            raise ConfigError(
                "sigma_neg, the smallest variance of the training weights' components, is 0; "
                "pass failure_sigma > 0"
            )
        if self.standardize:
            network.set_standardisation(queries, weights, sigma)
        else:
            network.set_sigma_neg(sigma)
        q_s, w_s = network.encode(queries, weights)  # (n, n_inputs), (n, D)
        buffer = FailureBuffer(self.failure_buffer, queries.shape[1], weights.shape[1], self.device)
        sigma_neg = network.sigma_neg
        radius = self.failure_radius
        cap = None if radius is None else weights.shape[1] * radius**2 * float(sigma_neg)  # of d^2
        rng = np.random.default_rng(self.seed)
        optimizer = torch.optim.Adam(network.parameters(), lr=self.learning_rate)
        history = MDNHistory()
        failure = torch.zeros((), device=self.device)
        for step in range(self.n_steps):
            if evaluation is not None and step > 0 and step % self.failure_every == 0:
                check, eval_q = evaluation
                q_f, w_f, share = failed_candidates(
                    network.mixture(eval_q), eval_q, check, self.failure_samples, rng
                )
                buffer.add(*network.encode(q_f, w_f))
                history.eval_steps.append(step)
                history.eval_success.append(share)
                history.buffer_size.append(len(buffer))
            params = network(q_s)
            nll = negative_log_likelihood(params, w_s)
            entropy = model_entropy_cost(params.log_weights)
            total = nll + self.entropy_weight * entropy if self.entropy_weight > 0 else nll
            if len(buffer) > 0:
                failure = failure_cost(
                    network(buffer.queries),
                    buffer.weights,
                    sigma_neg,
                    form=self.failure_form,
                    moves_means=self.failure_moves_means,
                    max_squared_distance=cap,
                ) / len(q_s)  # both sums over pairs divided by M (see the module docstring)
                total = total + self.failure_weight * failure
            optimizer.zero_grad()
            total.backward()
            optimizer.step()
            if step % self.history_every == 0 or step == self.n_steps - 1:
                history.record(step, total, nll, entropy, failure)
                if self.on_progress is not None:
                    self.on_progress(step + 1, self.n_steps)
        self.network, self.history = network.eval(), history

    def _predict(self, queries: np.ndarray) -> Mixture:
        return self._fitted().mixture(queries)

    def _save_state(self, directory: Path) -> None:
        torch.save(self._fitted().state_dict(), directory / "network.pt")

    def _load_state(self, directory: Path) -> None:
        try:
            state = torch.load(directory / "network.pt", map_location=self.device, weights_only=True)
            network = self._build()
            network.load_state_dict(state)
        except (OSError, RuntimeError, KeyError) as error:
            raise SerializationError(f"cannot read the MDN state in {directory}: {error}") from error
        self.network = network.eval()

    # ---------------------------------------------------------------- helpers
    def _build(self) -> MixtureDensityNetwork:
        """A freshly initialised network for n_inputs -> n_outputs, seeded by ``seed``."""
        assert self.n_inputs is not None and self.n_outputs is not None
        with torch.random.fork_rng(devices=[]):
            torch.manual_seed(self.seed)
            network = MixtureDensityNetwork(
                self.trunk(self.n_inputs),
                self.n_inputs,
                self.n_outputs,
                self.n_components,
                self.mixing_hidden,
                self.log_variance_range,
            )
        return network.to(self.device)

    def _evaluation(self, n_inputs: int) -> tuple[SuccessCheck, np.ndarray]:
        """The validated success check and (m_eval, n_inputs) evaluation queries given to fit()."""
        assert self._failure_setup is not None
        check, raw = self._failure_setup
        eval_q = finite_array("eval_queries", raw)
        eval_q = eval_q[None, :] if eval_q.ndim == 1 else eval_q
        if eval_q.ndim != 2 or eval_q.shape[1] != n_inputs or eval_q.shape[0] < 1:
            raise ShapeError(f"eval_queries must have shape (m, {n_inputs}) with m >= 1, got {eval_q.shape}")
        return check, eval_q

    def _fitted(self) -> MixtureDensityNetwork:
        if self.network is None:
            raise NotFittedError("MDN must be fitted before it is queried or saved")
        return self.network
