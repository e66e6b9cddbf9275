"""Experts of a mixture of experts (thesis sec. 4.2): K regressors, each trained on its samples.

An expert family trains its K experts from a hard assignment of the samples and, for
Leave-One-Out EM (4.5), also answers for every sample the prediction of its own expert
retrained without it. Two families:

- :class:`MLPExperts`: two-layer tanh networks (40 units per layer, as in fig. 4.2) in torch.
  All networks of one M-step - the K experts and, for LOO-EM, the N leave-one-out models - are
  ONE batched model whose weights have a leading model axis; per-model sample masks select
  the training data, and full-batch Adam trains them together. Adam's update is elementwise,
  so this is N + K independent trainings (up to float rounding) at the cost of one.
- :class:`GPExperts`: one scikit-learn GP per expert; the leave-one-out means have the closed
  form mu_-i = y_i - [K^-1 y]_i / [K^-1]_ii (Rasmussen & Williams eq. 5.12), with the
  hyperparameters of the expert fitted on all its samples.

Inputs and targets arrive standardised. A model trained on no sample - an empty expert, or the
leave-one-out model of a sample alone in its expert - predicts 0, the mean weights (for a GP
this is its prior mean), so an emptied expert can win samples back.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from itertools import pairwise
from pathlib import Path

import numpy as np
import torch
from scipy.linalg import cho_factor, cho_solve
from sklearn.gaussian_process import GaussianProcessRegressor

from vmp.exceptions import SerializationError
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


class BatchedMLP(torch.nn.Module):
    """B independent MLPs n_inputs -> hidden -> hidden -> n_outputs (tanh), weights (B, ...)."""

    def __init__(
        self, n_models: int, n_inputs: int, n_outputs: int, hidden: int, generator: torch.Generator
    ) -> None:
        super().__init__()
        self.sizes = (n_inputs, hidden, hidden, n_outputs)
        self.weights = torch.nn.ParameterList()
        self.biases = torch.nn.ParameterList()
        for fan_in, fan_out in pairwise(self.sizes):  # PyTorch's default Linear init
            bound = fan_in**-0.5
            self.weights.append(torch.nn.Parameter(_uniform((n_models, fan_in, fan_out), bound, generator)))
            self.biases.append(torch.nn.Parameter(_uniform((n_models, 1, fan_out), bound, generator)))

    def first(self, count: int) -> BatchedMLP:
        """A copy of the first ``count`` models."""
        n_inputs, hidden, _, n_outputs = self.sizes
        head = BatchedMLP(count, n_inputs, n_outputs, hidden, torch.Generator())
        with torch.no_grad():
            for mine, source in zip(head.parameters(), self.parameters(), strict=True):
                mine.copy_(source[:count])
        return head

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        """(B, n, n_inputs) -> (B, n, n_outputs)."""
        for layer, (weight, bias) in enumerate(zip(self.weights, self.biases, strict=True)):
            x = torch.baddbmm(bias, x, weight)
            if layer < len(self.weights) - 1:
                x = torch.tanh(x)
        return x


def train_masked(
    network: BatchedMLP, x: np.ndarray, y: np.ndarray, masks: np.ndarray, n_steps: int, learning_rate: float
) -> None:
    """Full-batch Adam on the mean squared error of every model over its own samples.

    Args:
        network: B models to train in place.
        x: (n, n_inputs) inputs shared by all models.
        y: (n, n_outputs) targets.
        masks: (B, n) bool, the samples each model learns from (a model without any stays put).
        n_steps: Adam steps.
        learning_rate: Adam step size.
    """
    inputs = _tensor(x).expand(len(masks), -1, -1)  # (B, n, n_inputs)
    targets, mask = _tensor(y), _tensor(masks)
    count = mask.sum(dim=1).clamp(min=1.0)  # (B,)
    optimiser = torch.optim.Adam(network.parameters(), lr=learning_rate, fused=True)
    for _ in range(n_steps):
        optimiser.zero_grad()
        squared = ((network(inputs) - targets) ** 2).sum(dim=2)  # (B, n)
        ((squared * mask).sum(dim=1) / count).sum().backward()  # models' losses are independent
        optimiser.step()


def _tensor(values: np.ndarray) -> torch.Tensor:
    """A float32 tensor (the MLPs' precision) from a numpy array."""
    return torch.as_tensor(values, dtype=torch.float32)


def _uniform(shape: tuple[int, ...], bound: float, generator: torch.Generator) -> torch.Tensor:
    return (torch.rand(shape, generator=generator, dtype=torch.float32) * 2.0 - 1.0) * bound


class MLPExperts(Experts):
    """K MLP experts, trained (with their leave-one-out models) as one batched torch model.

    Args:
        hidden: Units per hidden layer.
        n_steps: Full-batch Adam steps per M-step.
        learning_rate: Adam step size.
    """

    def __init__(
        self, n_experts: int, n_inputs: int, n_outputs: int, hidden: int, n_steps: int, learning_rate: float
    ) -> None:
        super().__init__(n_experts, n_inputs, n_outputs)
        self.hidden, self.n_steps, self.learning_rate = hidden, n_steps, learning_rate
        self.network = self._network(n_experts, 0)

    def _network(self, n_models: int, seed: int) -> BatchedMLP:
        generator = torch.Generator().manual_seed(seed)
        return BatchedMLP(n_models, self.n_inputs, self.n_outputs, self.hidden, generator)

    def _fit(
        self, x: np.ndarray, y: np.ndarray, labels: np.ndarray, leave_one_out: bool, seed: int
    ) -> np.ndarray:
        n, k = len(x), self.n_experts
        masks = labels[None, :] == np.arange(k)[:, None]  # (K, n)
        if leave_one_out:
            loo = (labels[None, :] == labels[:, None]) & ~np.eye(n, dtype=bool)  # (n, n)
            masks = np.vstack([masks, loo])
        network = self._network(len(masks), seed)
        train_masked(network, x, y, masks, self.n_steps, self.learning_rate)
        self.network = network.first(k)
        if not leave_one_out:
            return np.zeros((0, self.n_outputs))
        rows = torch.arange(n)
        with torch.no_grad():
            outputs = network(_tensor(x).expand(len(masks), -1, -1))  # (K + n, n, n_outputs)
        predictions = outputs[k + rows, rows].double().numpy()  # (n, n_outputs)
        predictions[~loo.any(axis=1)] = 0.0  # alone in its expert: the mean
        return predictions

    def _predict(self, x: np.ndarray) -> np.ndarray:
        with torch.no_grad():
            return self.network(_tensor(x).expand(self.n_experts, -1, -1)).double().numpy()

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
