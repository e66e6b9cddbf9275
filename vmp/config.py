"""Configuration of a position VMP as a frozen, validated dataclass."""

from __future__ import annotations

from dataclasses import asdict, dataclass, fields
from typing import Any

import numpy as np

from vmp._validate import positive
from vmp.basis import SquaredExponentialBasis
from vmp.elementary import check_kind
from vmp.exceptions import ConfigError

AUTO_RULES: tuple[str, ...] = ("band", "density")


@dataclass(frozen=True)
class VMPConfig:
    """Everything that defines a VMP before it sees data.

    Attributes:
        n_dims: Number of trajectory dimensions (>= 1).
        n_kernels: Kernels per dimension N (>= 1).
        elementary: "linear", "minjerk" (default: smooth, no kink at via-points), "optimized"
            or "zero" (h = 0: a ProMP).
        kernel_width: Kernel standard deviation in phase units; None = centre spacing.
        centre_low: Phase of the first kernel centre (default slightly below 0, so that f is
            as well represented at the goal as in the middle).
        centre_high: Phase of the last kernel centre (default slightly above 1).
        normalized_kernels: Divide the kernels by their sum (off in the thesis's VMP).
        regularization: Ridge lambda of eq. 3.7 (>= 0).
        sigma_f: Observation noise standard deviation Sigma_f^(1/2) of eq. 3.5 (>= 0).
        auto_rule: How mode="auto" decides (sec. 3.2.6): "band" conditions a via-point inside
            mean +- n_sigma * std in every dimension; "density" conditions it when the density
            of eq. 3.20 exceeds ``density_threshold``. Other via-points go through the
            elementary trajectory.
        n_sigma: Width of the band in standard deviations (> 0).
        density_threshold: Threshold eta of eq. 3.20 (> 0).
        optimize_order: Finite-difference order p of the A-norm (1 = piecewise line, 2 =
            smooth turns as fig. 3.4, default; 3 = smoother still).
        optimize_grid: Phase grid size of the A-norm optimisation.
    """

    n_dims: int
    n_kernels: int = 20
    elementary: str = "minjerk"
    kernel_width: float | None = None
    centre_low: float = -0.1
    centre_high: float = 1.1
    normalized_kernels: bool = False
    regularization: float = 1e-6
    sigma_f: float = 0.0
    auto_rule: str = "band"
    n_sigma: float = 2.0
    density_threshold: float = 0.8
    optimize_order: int = 2
    optimize_grid: int = 201

    def __post_init__(self) -> None:
        for name in ("n_dims", "n_kernels", "optimize_grid"):
            value = getattr(self, name)
            if not isinstance(value, (int, np.integer)) or isinstance(value, bool) or value < 1:
                raise ConfigError(f"{name} must be an integer >= 1, got {value!r}")
        check_kind(self.elementary)
        if self.auto_rule not in AUTO_RULES:
            raise ConfigError(f"auto_rule must be one of {list(AUTO_RULES)}, got {self.auto_rule!r}")
        if self.optimize_order not in (1, 2, 3):
            raise ConfigError(f"optimize_order must be 1, 2 or 3, got {self.optimize_order!r}")
        positive("regularization", self.regularization, allow_zero=True)
        positive("sigma_f", self.sigma_f, allow_zero=True)
        positive("n_sigma", self.n_sigma)
        positive("density_threshold", self.density_threshold)
        self.basis()  # validates the kernel parameters

    def basis(self) -> SquaredExponentialBasis:
        """The kernel basis this configuration describes."""
        return SquaredExponentialBasis(
            n_kernels=int(self.n_kernels),
            centre_low=self.centre_low,
            centre_high=self.centre_high,
            width=self.kernel_width,
            normalized=self.normalized_kernels,
        )

    def to_dict(self) -> dict[str, Any]:
        """Plain dict of the configuration."""
        return asdict(self)

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> VMPConfig:
        """Rebuild from :meth:`to_dict`, rejecting unknown keys by name."""
        known = {f.name for f in fields(cls)}
        unknown = sorted(set(data) - known)
        if unknown:
            raise ConfigError(f"unknown VMP configuration keys {unknown}; allowed: {sorted(known)}")
        return cls(**data)
