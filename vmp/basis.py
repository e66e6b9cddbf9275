"""Kernel bases for the shape modulation f(x) = psi(x)^T w.

Two families:

* :class:`SquaredExponentialBasis` - squared-exponential kernels (thesis eq. 3.4) on the
  phase of a discrete motion; not normalised by the kernel sum unless asked (a ProMP-style
  normalised basis is available for comparisons with peers).
* :class:`CosineExponentialBasis` - cosine-exponential (von Mises) kernels (eq. 5.4) on the
  angle of a periodic motion.

Both return values and first and second derivatives with respect to the phase.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from dataclasses import dataclass
from functools import cached_property
from typing import Any

import numpy as np
import numpy.typing as npt

from vmp._validate import finite_array, positive
from vmp.exceptions import ConfigError


class Basis(ABC):
    """A set of ``n_kernels`` scalar functions of the phase."""

    n_kernels: int

    @abstractmethod
    def __call__(self, x: npt.ArrayLike, order: int = 0) -> np.ndarray:
        """Evaluate the kernels or their derivatives.

        Args:
            x: (n,) phases.
            order: 0 for the values, 1 or 2 for the derivatives with respect to x.

        Returns:
            (n, n_kernels) matrix Psi (or its derivative).
        """

    @abstractmethod
    def to_dict(self) -> dict[str, Any]:
        """Plain-dict description that :func:`basis_from_dict` reads back."""


def _check_order(order: int) -> None:
    if order not in (0, 1, 2):
        raise ConfigError(f"derivative order must be 0, 1 or 2, got {order!r}")


@dataclass(frozen=True)
class SquaredExponentialBasis(Basis):
    """Squared-exponential kernels psi_i(x) = exp(-(x - c_i)^2 / (2 sigma^2)) (eq. 3.4).

    Attributes:
        n_kernels: Number of kernels N >= 1.
        centre_low: Phase of the first centre.
        centre_high: Phase of the last centre; centres are spread evenly in between.
        width: Kernel standard deviation sigma in phase units. None picks the centre spacing
            (or 0.25 for a single kernel).
        normalized: Divide by the kernel sum at each phase (as a DMP or a ProMP does). The VMP
            of the thesis does not normalise; the option exists for comparisons with peers.
    """

    n_kernels: int = 20
    centre_low: float = 0.0
    centre_high: float = 1.0
    width: float | None = None
    normalized: bool = False

    def __post_init__(self) -> None:
        if not isinstance(self.n_kernels, (int, np.integer)) or self.n_kernels < 1:
            raise ConfigError(f"n_kernels must be an integer >= 1, got {self.n_kernels!r}")
        finite_array("centre_low", self.centre_low)
        finite_array("centre_high", self.centre_high)
        if self.width is not None:
            positive("width", self.width)

    @cached_property
    def centres(self) -> np.ndarray:
        """(n_kernels,) kernel centres (read-only)."""
        centres = np.linspace(self.centre_low, self.centre_high, self.n_kernels)
        centres.setflags(write=False)
        return centres

    @cached_property
    def sigma(self) -> float:
        """Kernel standard deviation actually used."""
        if self.width is not None:
            return float(self.width)
        if self.n_kernels == 1:
            return 0.25
        return abs(self.centre_high - self.centre_low) / (self.n_kernels - 1) or 0.25

    def __call__(self, x: npt.ArrayLike, order: int = 0) -> np.ndarray:
        _check_order(order)
        if type(x) is not np.ndarray or x.ndim != 1 or x.dtype != np.float64:
            x = np.atleast_1d(np.asarray(x, dtype=float))
        inv_var = 1.0 / self.sigma**2
        diff = x[:, None] - self.centres  # (n, N)
        psi = np.exp((-0.5 * inv_var) * (diff * diff))
        d1 = -inv_var * diff * psi if order or self.normalized else None
        if not self.normalized:
            if order == 0:
                return psi
            if order == 1:
                return d1  # type: ignore[return-value]
            return (inv_var**2 * diff**2 - inv_var) * psi
        # Normalised kernels: phi = psi / s with s = sum(psi); quotient rule.
        s = psi.sum(axis=1, keepdims=True)
        phi = psi / s
        if order == 0:
            return phi
        assert d1 is not None
        s1 = d1.sum(axis=1, keepdims=True)
        dphi = (d1 - phi * s1) / s
        if order == 1:
            return dphi
        d2 = (inv_var**2 * diff**2 - inv_var) * psi
        s2 = d2.sum(axis=1, keepdims=True)
        return (d2 - 2.0 * dphi * s1 - phi * s2) / s

    def to_dict(self) -> dict[str, Any]:
        return {
            "kind": "squared_exponential",
            "n_kernels": int(self.n_kernels),
            "centre_low": float(self.centre_low),
            "centre_high": float(self.centre_high),
            "width": None if self.width is None else float(self.width),
            "normalized": bool(self.normalized),
        }


@dataclass(frozen=True)
class CosineExponentialBasis(Basis):
    """Cosine-exponential kernels psi_i(x) = exp(h (cos(x - c_i) - 1)) (eq. 5.4).

    The phase x of a periodic motion is an angle in radians; one period is 2 pi.

    Attributes:
        n_kernels: Number of kernels N >= 1, centres spread evenly over [0, 2 pi).
        concentration: The concentration h > 0 (larger is narrower). None picks 2.5 N, which
            gives neighbouring kernels a similar overlap for every N.
    """

    n_kernels: int = 20
    concentration: float | None = None

    def __post_init__(self) -> None:
        if not isinstance(self.n_kernels, (int, np.integer)) or self.n_kernels < 1:
            raise ConfigError(f"n_kernels must be an integer >= 1, got {self.n_kernels!r}")
        if self.concentration is not None:
            positive("concentration", self.concentration)

    @cached_property
    def centres(self) -> np.ndarray:
        """(n_kernels,) kernel centres in radians (read-only)."""
        centres = np.linspace(0.0, 2.0 * np.pi, self.n_kernels, endpoint=False)
        centres.setflags(write=False)
        return centres

    @property
    def h(self) -> float:
        """Concentration actually used."""
        return float(self.concentration) if self.concentration is not None else 2.5 * self.n_kernels

    def __call__(self, x: npt.ArrayLike, order: int = 0) -> np.ndarray:
        _check_order(order)
        x = np.atleast_1d(np.asarray(x, dtype=float))
        angle = x[:, None] - self.centres[None, :]
        psi = np.exp(self.h * (np.cos(angle) - 1.0))
        if order == 0:
            return psi
        sin = np.sin(angle)
        if order == 1:
            return -self.h * sin * psi
        return (self.h**2 * sin**2 - self.h * np.cos(angle)) * psi

    def to_dict(self) -> dict[str, Any]:
        return {
            "kind": "cosine_exponential",
            "n_kernels": int(self.n_kernels),
            "concentration": None if self.concentration is None else float(self.concentration),
        }


def basis_from_dict(data: dict[str, Any]) -> Basis:
    """Rebuild a basis written by ``Basis.to_dict``."""
    from vmp.lwr import DmpBasis

    kinds: dict[str, type[Basis]] = {
        "squared_exponential": SquaredExponentialBasis,
        "cosine_exponential": CosineExponentialBasis,
        "dmp": DmpBasis,
    }
    kind = data.get("kind")
    if kind not in kinds:
        raise ConfigError(f"basis kind must be one of {sorted(kinds)}, got {kind!r}")
    fields = {key: value for key, value in data.items() if key != "kind"}
    return kinds[kind](**fields)
