"""Via-points: where the trajectory must pass, at which phase, how firmly.

A via-point is the triple (x*, y*, Sigma*) of thesis sec. 3.2.2: the phase x* in [0, 1], the
value y*, and its uncertainty. Here the uncertainty is a standard deviation ``sigma`` per
dimension (0 = hard: the trajectory passes exactly). Start (x = 1) and goal (x = 0) are
via-points too. A via-point may also fix the phase derivatives dy/dx and d2y/dx2 there, which
online re-planning uses to continue from the robot's current state without a jump.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from functools import lru_cache
from typing import Any, Literal

import numpy as np

from vmp._validate import finite_array, phase
from vmp.exceptions import ConfigError, ShapeError

InsertionMode = Literal["auto", "elementary", "conditioning"]
INSERTION_MODES: tuple[str, ...] = ("auto", "elementary", "conditioning")


@dataclass(frozen=True)
class ViaPoint:
    """A point the trajectory must pass through.

    Attributes:
        x: Phase in [0, 1] (1 = start, 0 = goal).
        y: (n_dims,) value at that phase.
        sigma: Standard deviation of the via-point, a scalar or (n_dims,), >= 0. Zero makes it
            hard: mean and every sample pass exactly through ``y``.
        phase_velocity: Optional (n_dims,) dy/dx required at the via-point.
        phase_acceleration: Optional (n_dims,) d2y/dx2 required at the via-point.
    """

    x: float
    y: np.ndarray
    sigma: np.ndarray | float = 0.0
    phase_velocity: np.ndarray | None = None
    phase_acceleration: np.ndarray | None = None
    #: What a compiled model's reusable parts depend on: phase, which derivatives are fixed, sigma.
    structure: tuple[float, bool, bool, bytes] = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        object.__setattr__(self, "x", phase("via-point phase x", self.x))
        y = finite_array("via-point y", self.y)
        if y.ndim != 1:
            y = np.atleast_1d(y)
            if y.ndim != 1:
                raise ShapeError(f"via-point y must be a vector, got shape {y.shape}")
        elif y is self.y and y.flags.writeable:
            y = y.copy()  # frozen below: never the caller's array
        if isinstance(self.sigma, (float, int)) and math.isfinite(self.sigma) and self.sigma >= 0:
            sigma = _constant(y.shape[0], float(self.sigma))
        else:
            sigma = finite_array("via-point sigma", self.sigma)
            if sigma.ndim == 0:
                sigma = np.full(y.shape, float(sigma))
            elif sigma is self.sigma and sigma.flags.writeable:
                sigma = sigma.copy()
            if sigma.shape != y.shape:
                raise ShapeError(f"via-point sigma must be a scalar or of shape {y.shape}, got {sigma.shape}")
            if (sigma < 0).any():
                raise ConfigError(f"via-point sigma must be >= 0, got {sigma.tolist()}")
        for name in ("phase_velocity", "phase_acceleration"):
            value = getattr(self, name)
            if value is not None:
                array = finite_array(f"via-point {name}", value, ndim=1)
                array = array.copy() if array is value and array.flags.writeable else array
                if array.shape != y.shape:
                    raise ShapeError(f"via-point {name} must have shape {y.shape}, got {array.shape}")
                array.setflags(write=False)
                object.__setattr__(self, name, array)
        y.setflags(write=False)
        sigma.setflags(write=False)
        object.__setattr__(self, "y", y)
        object.__setattr__(self, "sigma", sigma)
        structure = (self.x, self.phase_velocity is None, self.phase_acceleration is None, sigma.tobytes())
        object.__setattr__(self, "structure", structure)

    @property
    def n_dims(self) -> int:
        """Dimension of the via-point value."""
        return int(self.y.shape[0])

    @property
    def is_hard(self) -> bool:
        """True when every dimension has zero standard deviation."""
        return bool(np.all(np.asarray(self.sigma) == 0.0))

    def to_dict(self) -> dict[str, Any]:
        """Plain-dict form with lists of floats (exact round trip)."""
        data: dict[str, Any] = {"x": self.x, "y": self.y.tolist(), "sigma": np.asarray(self.sigma).tolist()}
        for name in ("phase_velocity", "phase_acceleration"):
            value = getattr(self, name)
            data[name] = None if value is None else value.tolist()
        return data

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> ViaPoint:
        """Rebuild a via-point written by :meth:`to_dict`."""
        return cls(
            x=data["x"],
            y=np.asarray(data["y"], dtype=float),
            sigma=np.asarray(data.get("sigma", 0.0), dtype=float),
            phase_velocity=None if data.get("phase_velocity") is None else np.asarray(data["phase_velocity"]),
            phase_acceleration=None
            if data.get("phase_acceleration") is None
            else np.asarray(data["phase_acceleration"]),
        )


@lru_cache(maxsize=64)
def _constant(n_dims: int, value: float) -> np.ndarray:
    """A read-only (n_dims,) array of ``value``, shared by every via-point with that scalar sigma."""
    array = np.full(n_dims, value)
    array.setflags(write=False)
    return array


def check_mode(mode: str) -> str:
    """Return ``mode`` if it is a valid insertion mode, else raise ConfigError."""
    if mode not in INSERTION_MODES:
        raise ConfigError(f"via-point mode must be one of {list(INSERTION_MODES)}, got {mode!r}")
    return mode
