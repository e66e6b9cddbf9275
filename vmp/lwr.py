"""Locally weighted regression over a kernel basis, batch and incremental (thesis eq. 2.17-2.22).

f(x) = sum_i psi_i(x) w_i / sum_i psi_i(x) (eq. 2.14) with each weight the psi-weighted mean of
its targets (eq. 2.18), updated one sample at a time by eq. 2.19-2.22. Used by the DMP
baselines for their forcing term and by the force coupling term of chapter 5. ``DmpBasis``
places squared-exponential kernels at the phases of evenly spaced times of an exponential
canonical system, each with its own width.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Protocol

import numpy as np
import numpy.typing as npt

from vmp._validate import finite_array, positive
from vmp.basis import Basis
from vmp.exceptions import ConfigError, ShapeError


@dataclass(frozen=True)
class DmpBasis(Basis):
    """Squared-exponential kernels in phase (eq. 2.15) centred at evenly spaced times.

    Centre i sits at the phase of time i / (N - 1) of the motion, c_i = final_phase^(i / (N - 1)),
    so the kernels are dense where the exponential phase moves slowly. Kernel i has the width
    sigma_i = width_factor * |c_i - c_{i+1}| (the last one copies its neighbour's).

    Attributes:
        n_kernels: Number of kernels N >= 2.
        final_phase: Phase x(tau) of the last centre, in (0, 1).
        width_factor: Width relative to the centre spacing, > 0. Narrow kernels (0.5) keep the
            local averages of LWR close to the target; wider ones smooth it.
    """

    n_kernels: int = 50
    final_phase: float = 0.01
    width_factor: float = 0.5

    def __post_init__(self) -> None:
        if not isinstance(self.n_kernels, (int, np.integer)) or self.n_kernels < 2:
            raise ConfigError(f"n_kernels must be an integer >= 2, got {self.n_kernels!r}")
        if not 0.0 < float(self.final_phase) < 1.0:
            raise ConfigError(f"final_phase must lie in (0, 1), got {self.final_phase!r}")
        positive("width_factor", self.width_factor)

    @property
    def centres(self) -> np.ndarray:
        """(n_kernels,) centres from 1 down to final_phase."""
        return float(self.final_phase) ** np.linspace(0.0, 1.0, self.n_kernels)

    @property
    def sigmas(self) -> np.ndarray:
        """(n_kernels,) kernel standard deviations in phase units."""
        spacing = -np.diff(self.centres)
        return self.width_factor * np.append(spacing, spacing[-1])

    def __call__(self, x: npt.ArrayLike, order: int = 0) -> np.ndarray:
        if order not in (0, 1, 2):
            raise ConfigError(f"derivative order must be 0, 1 or 2, got {order!r}")
        inv_var = 1.0 / self.sigmas**2  # (N,)
        diff = np.atleast_1d(np.asarray(x, dtype=float))[:, None] - self.centres  # (n, N)
        psi = np.exp(-0.5 * inv_var * diff**2)
        if order == 0:
            return psi
        if order == 1:
            return -inv_var * diff * psi
        return (inv_var**2 * diff**2 - inv_var) * psi

    def to_dict(self) -> dict[str, Any]:
        return {
            "kind": "dmp",
            "n_kernels": int(self.n_kernels),
            "final_phase": float(self.final_phase),
            "width_factor": float(self.width_factor),
        }


class Kernels(Protocol):
    """Unnormalised kernels psi_k over some input: a :class:`~vmp.basis.Basis` of the phase, or
    kernels over a surface (:class:`vmp.control.coupling.SurfaceKernels`)."""

    @property
    def n_kernels(self) -> int:
        """Number of kernels N."""

    def __call__(self, x: np.ndarray, /) -> np.ndarray:
        """(m, N) activations of m inputs: (m,) phases or (m, d) points."""


class IncrementalLWR:
    """Locally weighted regression of f(x) with one constant per kernel (eq. 2.17-2.22).

    Keeps for every kernel k its weight w_k and kernel mass S_k = sum_t psi_k(x_t) = 1 / P_k.
    A batch of samples updates w_k += sum_j psi_k(x_j) (f_j - w_k) / S_k,new, which for one
    sample is eq. 2.19 / 2.22 and after any sequence of batches equals the batch solution 2.18.

    Args:
        basis: Kernels psi_k (unnormalised; any :class:`Basis`, e.g. on an angle for a periodic
            motion, or any :class:`Kernels` over d-dimensional inputs).
        n_dims: Number of output dimensions.
        prior: Initial kernel mass 1 / P_0 >= 0. 0 gives exactly eq. 2.18; the thesis starts
            from P_0 = 1 (prior 1), which shrinks w_k by S_k / (1 + S_k) towards 0.
    """

    def __init__(self, basis: Basis | Kernels, n_dims: int = 1, prior: float = 0.0) -> None:
        if not isinstance(n_dims, (int, np.integer)) or n_dims < 1:
            raise ConfigError(f"n_dims must be an integer >= 1, got {n_dims!r}")
        self.basis = basis
        self.n_dims = int(n_dims)
        self._mass = np.full(basis.n_kernels, positive("prior", prior, allow_zero=True))
        self._weights = np.zeros((basis.n_kernels, self.n_dims))

    @property
    def weights(self) -> np.ndarray:
        """(n_kernels, n_dims) copy of the weights w."""
        return self._weights.copy()

    @property
    def kernel_mass(self) -> np.ndarray:
        """(n_kernels,) accumulated kernel activations S_k = 1 / P_k."""
        return self._mass.copy()

    def update(self, x: npt.ArrayLike, f: npt.ArrayLike) -> None:
        """Add samples (x_j, f_j).

        Args:
            x: Phase (scalar) or (m,) phases; for kernels over d-dimensional inputs, (m, d).
            f: (n_dims,) target for one input, or (m, n_dims) targets.
        """
        x = np.atleast_1d(finite_array("x", x))
        if x.ndim > 2:
            raise ShapeError(f"x must be a scalar, (m,) phases or (m, d) points, got shape {x.shape}")
        m = x.shape[0]
        f = finite_array("f", f)
        if f.ndim <= 1 and (m == 1 or self.n_dims == 1) and f.size == m * self.n_dims:
            f = f.reshape(m, self.n_dims)
        if f.shape != (m, self.n_dims):
            raise ShapeError(f"f must have shape ({m}, {self.n_dims}) for {m} inputs, got {f.shape}")
        psi = self.basis(x)  # (m, N)
        self._mass = self._mass + psi.sum(axis=0)
        step = psi.T @ f - psi.sum(axis=0)[:, None] * self._weights  # (N, n_dims)
        has_data = self._mass > 0
        self._weights[has_data] += step[has_data] / self._mass[has_data, None]

    def predict(self, x: npt.ArrayLike) -> np.ndarray:
        """(m, n_dims) normalised kernel regression f(x) = sum psi_k w_k / sum psi_k (eq. 2.14);
        0 where every kernel has underflowed."""
        psi = self.basis(np.atleast_1d(finite_array("x", x)))  # (m, N)
        total = psi.sum(axis=1, keepdims=True)
        return np.divide(
            psi @ self._weights, total, out=np.zeros((psi.shape[0], self.n_dims)), where=total > 0
        )
