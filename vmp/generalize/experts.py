"""Experts of a mixture of experts (thesis sec. 4.2): K regressors, each trained on its samples.

An expert family trains its K experts from a hard assignment of the samples and, for
Leave-One-Out EM (4.5), also answers for every sample the prediction of its own expert
retrained without it. Two families:

- :class:`MLPExperts`: two-layer tanh networks (40 units per layer, as in fig. 4.2) in torch,
  trained in batches (:mod:`vmp.generalize.batched_mlp`). The K experts are one batch, trained
  for ``n_steps`` Adam steps, in plain EM and LOO-EM alike. The leave-one-out model of sample i
  is a network of its own initialisation (model K + i of the seeded batch of K + n) trained on
  the other samples of its expert for ``loo_steps`` Adam steps, fewer than the experts' (the
  mixture's defaults: 100 against 2000): an early-stopped model, at about loo_steps / n_steps of
  the cost of a fully trained one. Each expert's m leave-one-out models are one batch computed
  on its m samples only (or a few more, see there): sum_k m_k^2 network-samples per Adam step.
  With loo_steps = n_steps these are the fully trained leave-one-out models of the thesis (on
  the generalization benchmark the LOO-EM labels are then those of the earlier code, bit for bit).
- :class:`GPExperts`: one scikit-learn GP per expert; the leave-one-out means have the closed
  form mu_-i = y_i - [K^-1 y]_i / [K^-1]_ii (Rasmussen & Williams eq. 5.12), with the
  hyperparameters of the expert fitted on all its samples.

Inputs and targets arrive standardised. A model trained on no sample - an empty expert, or the
leave-one-out model of a sample alone in its expert - predicts 0, the mean weights (for a GP
this is its prior mean), so an emptied expert can win samples back.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from pathlib import Path

import numpy as np
import torch
from scipy.linalg import cho_factor, cho_solve
from sklearn.gaussian_process import GaussianProcessRegressor

from vmp.exceptions import SerializationError
from vmp.generalize.batched_mlp import BatchedMLP, train_masked
from vmp.generalize.regression import gp_kernel


class Experts(ABC):
    """K regressors on standardised data; ``fit`` may also return leave-one-out predictions."""

    def __init__(self, n_experts: int, n_inputs: int, n_outputs: int) -> None:
        self.n_experts, self.n_inputs, self.n_outputs = n_experts, n_inputs, n_outputs
        self.used = np.zeros(n_experts, dtype=bool)  # (K,) experts that have samples

    def fit(
        self, x: np.ndarray, y: np.ndarray, labels: np.ndarray, leave_one_out: bool, seed: int
    ) -> np.ndarray:
        """Train expert k on the samples labelled k.

        Args:
            x: (n, n_inputs) standardised queries.
            y: (n, n_outputs) standardised weights.
            labels: (n,) expert index of every sample, in [0, K).
            leave_one_out: Also compute the leave-one-out predictions.
            seed: Seed of this training.

        Returns:
            (n, n_outputs) prediction at x_i of expert labels[i] trained without sample i (0, the
            mean, where that expert has no other sample), or an empty (0, n_outputs) array.
        """
        self.used = np.isin(np.arange(self.n_experts), labels)
        return self._fit(x, y, labels, leave_one_out, seed)

    def predict(self, x: np.ndarray) -> np.ndarray:
        """(K, m, n_outputs) every expert's prediction for (m, n_inputs) standardised queries."""
        return np.where(self.used[:, None, None], self._predict(x), 0.0)

    def load(self, directory: Path, x: np.ndarray, y: np.ndarray, labels: np.ndarray) -> None:
        """Read what :meth:`save` wrote; x, y, labels are the final training data and assignment."""
        self.used = np.isin(np.arange(self.n_experts), labels)
        self._load(directory, x, y, labels)

    @abstractmethod
    def _fit(
        self, x: np.ndarray, y: np.ndarray, labels: np.ndarray, leave_one_out: bool, seed: int
    ) -> np.ndarray:
        """:meth:`fit` without the bookkeeping."""

    @abstractmethod
    def _predict(self, x: np.ndarray) -> np.ndarray:
        """(K, m, n_outputs) raw predictions of the experts."""

    @abstractmethod
    def save(self, directory: Path) -> None:
        """Write the trained experts into ``directory`` (no pickle)."""

    @abstractmethod
    def _load(self, directory: Path, x: np.ndarray, y: np.ndarray, labels: np.ndarray) -> None:
        """:meth:`load` without the bookkeeping."""


class MLPExperts(Experts):
    """K MLP experts (and, for LOO-EM, one leave-one-out MLP per sample) as batched torch models.

    Args:
        hidden: Units per hidden layer.
        n_steps: Full-batch Adam steps of the experts per M-step.
        learning_rate: Adam step size.
        loo_steps: Full-batch Adam steps of every leave-one-out model per M-step.
    """

    def __init__(
        self,
        n_experts: int,
        n_inputs: int,
        n_outputs: int,
        hidden: int,
        n_steps: int,
        learning_rate: float,
        loo_steps: int,
    ) -> None:
        super().__init__(n_experts, n_inputs, n_outputs)
        self.hidden, self.n_steps, self.learning_rate = hidden, n_steps, learning_rate
        self.loo_steps = loo_steps
        self.network = self._network(n_experts, 0)

    def _network(self, n_models: int, seed: int) -> BatchedMLP:
        generator = torch.Generator().manual_seed(seed)
        return BatchedMLP(n_models, self.n_inputs, self.n_outputs, self.hidden, generator)

    def _fit(
        self, x: np.ndarray, y: np.ndarray, labels: np.ndarray, leave_one_out: bool, seed: int
    ) -> np.ndarray:
        n, k = len(x), self.n_experts
        initial = self._network(k + n if leave_one_out else k, seed)  # the K experts, then n LOO models
        self.network = initial.take(np.arange(k)) if leave_one_out else initial
        masks = labels == np.arange(k)[:, None]  # (K, n); an empty expert stays as initialised
        train_masked(self.network, x, y, masks, self.n_steps, self.learning_rate)
        if not leave_one_out:
            return np.zeros((0, self.n_outputs))
        predictions = np.zeros((n, self.n_outputs))  # alone in its expert: 0, the mean
        for expert in np.unique(labels):
            mine = np.flatnonzero(labels == expert)  # (m,)
            if len(mine) < 2:
                continue
            group = initial.take(k + mine)  # model j leaves out sample mine[j]
            without = masks[expert] & (np.arange(n) != mine[:, None])  # (m, n)
            train_masked(group, x, y, without, self.loo_steps, self.learning_rate)
            outputs = group.evaluate(x[mine])  # (m, m, n_outputs): model j at sample mine[j']
            predictions[mine] = outputs[np.arange(len(mine)), np.arange(len(mine))]
        return predictions

    def _predict(self, x: np.ndarray) -> np.ndarray:
        return self.network.evaluate(x)

    def save(self, directory: Path) -> None:
        torch.save(self.network.state_dict(), directory / "experts.pt")

    def _load(self, directory: Path, x: np.ndarray, y: np.ndarray, labels: np.ndarray) -> None:
        try:
            state = torch.load(directory / "experts.pt", weights_only=True)
            self.network.load_state_dict(state)
        except (OSError, RuntimeError) as error:
            raise SerializationError(f"cannot read the MLP experts in {directory}: {error}") from error


class GPExperts(Experts):
    """K Gaussian processes (squared-exponential kernel + noise, hyperparameters fitted per expert).

    Their training is deterministic: ``fit`` ignores ``seed``.
    """

    def __init__(self, n_experts: int, n_inputs: int, n_outputs: int) -> None:
        super().__init__(n_experts, n_inputs, n_outputs)
        self.models: list[GaussianProcessRegressor | None] = [None] * n_experts

    @staticmethod
    def _refit(x: np.ndarray, y: np.ndarray, theta: np.ndarray) -> GaussianProcessRegressor:
        """A GP with fixed log-hyperparameters (the path shared by fit and load)."""
        return GaussianProcessRegressor(gp_kernel("se").clone_with_theta(theta), optimizer=None).fit(x, y)

    def _fit(
        self, x: np.ndarray, y: np.ndarray, labels: np.ndarray, leave_one_out: bool, seed: int
    ) -> np.ndarray:
        predictions = np.zeros_like(y) if leave_one_out else np.zeros((0, self.n_outputs))
        for k in range(self.n_experts):
            mine = labels == k
            if not mine.any():
                self.models[k] = None
                continue
            search = GaussianProcessRegressor(gp_kernel("se")).fit(x[mine], y[mine])
            model = self.models[k] = self._refit(x[mine], y[mine], search.kernel_.theta)
            if leave_one_out:
                covariance = model.kernel_(x[mine]) + model.alpha * np.eye(int(mine.sum()))
                inverse = cho_solve(cho_factor(covariance), np.eye(len(covariance)))
                predictions[mine] = y[mine] - (inverse @ y[mine]) / np.diag(inverse)[:, None]
        return predictions

    def _predict(self, x: np.ndarray) -> np.ndarray:
        return np.stack(
            [
                np.zeros((len(x), self.n_outputs)) if m is None else m.predict(x).reshape(len(x), -1)
                for m in self.models
            ]
        )

    def save(self, directory: Path) -> None:
        thetas = [gp_kernel("se").theta if m is None else m.kernel_.theta for m in self.models]
        np.savez(directory / "experts.npz", theta=np.stack(thetas))

    def _load(self, directory: Path, x: np.ndarray, y: np.ndarray, labels: np.ndarray) -> None:
        try:
            with np.load(directory / "experts.npz", allow_pickle=False) as archive:
                thetas = archive["theta"]
        except (OSError, KeyError, ValueError) as error:
            raise SerializationError(f"cannot read the GP experts in {directory}: {error}") from error
        self.models = [
            self._refit(x[labels == k], y[labels == k], thetas[k]) if used else None
            for k, used in enumerate(self.used)
        ]
