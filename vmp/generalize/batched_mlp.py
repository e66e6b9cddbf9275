"""B independent small MLPs in one torch model, trained together on masked samples.

The weights carry a leading model axis, so one batched matrix product evaluates every model.
:func:`train_masked` fits each model to its own samples by full-batch Adam; Adam's update is
elementwise and the models' losses are independent, so model b trains as it would alone.

Only the samples some model learns from are computed. In exact arithmetic that changes
nothing; in float32 it can change last bits, which these fits amplify (one ulp on one initial
bias of every network changes the leave-one-out predictions of a 2000-step M-step of the
generalization benchmark by up to 0.07 in standardised units, and can move a LOO-EM label). So
the computation keeps what fixes the rounding: the gradient is written out with the operations
torch's autograd uses for the masked loss over all n samples, the bias gradients are summed
over all n rows with zeros at the samples left out, and enough rows are computed to keep every
batched product on the kernel it takes over all n (4, since MKL rounds products of 1 to 3 rows
otherwise, and 400 multiply-adds a matrix, below which torch multiplies with its own loop:
``bmm_out_or_baddbmm_`` in aten/native/LinearAlgebra.cpp). Measured with torch 2.13 and MKL (AVX2), a model then trains
bit for bit as over all n samples for the benchmark's layer widths (10 -> 40 -> 40 -> 40) and in
the tests' 1-D fits, though not for every width: MKL rounds the rows of a 40 -> 10 product, and
now and then of a 40 -> 1 product, by their position in the matrix.
"""

from __future__ import annotations

from itertools import pairwise

import numpy as np
import torch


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

    def take(self, rows: np.ndarray) -> BatchedMLP:
        """A copy of the models at ``rows`` (r,), in that order."""
        n_inputs, hidden, _, n_outputs = self.sizes
        taken = BatchedMLP(len(rows), n_inputs, n_outputs, hidden, torch.Generator())
        taken.put(np.arange(len(rows)), self, rows)
        return taken

    def put(self, rows: np.ndarray, source: BatchedMLP, source_rows: np.ndarray) -> None:
        """Overwrite the models at ``rows`` (r,) with those of ``source`` at ``source_rows`` (r,)."""
        index, source_index = torch.as_tensor(rows), torch.as_tensor(source_rows)
        with torch.no_grad():
            for mine, theirs in zip(self.parameters(), source.parameters(), strict=True):
                mine[index] = theirs[source_index]

    def layers(self, x: torch.Tensor) -> list[torch.Tensor]:
        """The input (B, n, n_inputs), both hidden layers' outputs and the output (B, n, n_outputs)."""
        outputs = [x]
        for layer, (weight, bias) in enumerate(zip(self.weights, self.biases, strict=True)):
            x = torch.baddbmm(bias, x, weight)
            if layer < len(self.weights) - 1:
                x = torch.tanh(x)
            outputs.append(x)
        return outputs

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        """(B, n, n_inputs) -> (B, n, n_outputs)."""
        return self.layers(x)[-1]

    def evaluate(self, x: np.ndarray) -> np.ndarray:
        """(B, n, n_outputs) outputs of every model at the (n, n_inputs) inputs x, in float64."""
        with torch.no_grad():
            return self(_tensor(x).expand(len(self.weights[0]), -1, -1)).double().numpy()


def train_masked(
    network: BatchedMLP, x: np.ndarray, y: np.ndarray, masks: np.ndarray, n_steps: int, learning_rate: float
) -> None:
    """Full-batch Adam on the mean squared error of every model over its own samples.

    The loss is sum_b (sum_i mask_bi ||f_b(x_i) - y_i||^2) / max(1, sum_i mask_bi), its gradient
    that of torch's autograd bit for bit (see the module docstring).

    Args:
        network: B models to train in place.
        x: (n, n_inputs) inputs shared by all models.
        y: (n, n_outputs) targets.
        masks: (B, n) bool, the samples each model learns from (a model without any stays put).
        n_steps: Adam steps.
        learning_rate: Adam step size.
    """
    # the samples some model learns from, then the first others up to the fewest rows that keep
    # the products on their kernels (module docstring; a layer a -> b takes m a b multiply-adds)
    kept = np.any(masks, axis=0).astype(bool)  # (n,)
    fewest = min(len(x), max(4, -(-400 // min(a * b for a, b in pairwise(network.sizes)))))
    kept[np.flatnonzero(~kept)[: max(0, fewest - kept.sum())]] = True
    rows = np.flatnonzero(kept)  # (m,)
    inputs = _tensor(x[rows]).expand(len(masks), -1, -1)  # (B, m, n_inputs)
    targets, mask = _tensor(y[rows]), _tensor(masks[:, rows])  # (m, n_outputs), (B, m)
    count = mask.sum(dim=1).clamp(min=1.0)  # (B,)
    scale = (torch.ones_like(count) / count)[:, None] * mask  # (B, m) d loss / d squared error
    # (B, n, width) per layer, zero but at the rows computed: the bias gradients' sums over all n
    spread = (
        [torch.zeros(len(masks), len(x), b.shape[2]) for b in network.biases] if len(rows) < len(x) else []
    )
    index = torch.as_tensor(rows)
    optimiser = torch.optim.Adam(network.parameters(), lr=learning_rate, fused=True)
    with torch.no_grad():
        for _ in range(n_steps):
            outputs = network.layers(inputs)
            grad = scale[:, :, None] * (2.0 * (outputs[-1] - targets))  # (B, m, n_outputs)
            for layer in reversed(range(len(network.weights))):
                weight, bias = network.weights[layer], network.biases[layer]
                weight.grad = outputs[layer].transpose(1, 2).bmm(grad)
                every = spread[layer].index_copy_(1, index, grad) if spread else grad
                bias.grad = every.sum(dim=1, keepdim=True)
                if layer:  # through the tanh of the layer below
                    grad = torch.ops.aten.tanh_backward(grad.bmm(weight.transpose(1, 2)), outputs[layer])
            optimiser.step()


def _tensor(values: np.ndarray) -> torch.Tensor:
    """A contiguous float32 tensor (the MLPs' precision; the layout fixes the order of sums)."""
    return torch.as_tensor(np.ascontiguousarray(values), dtype=torch.float32)


def _uniform(shape: tuple[int, ...], bound: float, generator: torch.Generator) -> torch.Tensor:
    return (torch.rand(shape, generator=generator, dtype=torch.float32) * 2.0 - 1.0) * bound
