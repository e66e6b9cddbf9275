"""The linear canonical system of a discrete VMP and phase stopping.

The phase x runs from 1 (start) to 0 (end): x(t) = 1 - t / T, with T the duration (temporal
factor, thesis sec. 3.2.5). Derivatives in time follow from d/dt = (dx/dt) d/dx = -(1/T) d/dx.
Phase stopping (eq. 2.26) slows the phase when the robot cannot follow.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from vmp._validate import finite_array, phases, positive


@dataclass(frozen=True)
class LinearPhase:
    """x(t) = 1 - t / duration, clipped to [0, 1].

    Attributes:
        duration: Duration T of the motion in [s].
    """

    duration: float = 1.0

    def __post_init__(self) -> None:
        positive("duration", self.duration)

    @property
    def rate(self) -> float:
        """dx/dt in [1/s] (negative)."""
        return -1.0 / self.duration

    def phase(self, t: npt.ArrayLike) -> np.ndarray:
        """(n,) phases of the times ``t`` in [s] (clipped to [0, 1])."""
        t = np.atleast_1d(finite_array("t", t))
        return np.clip(1.0 - t / self.duration, 0.0, 1.0)

    def time(self, x: npt.ArrayLike) -> np.ndarray:
        """(n,) times in [s] of the phases ``x``."""
        return (1.0 - phases("x", x)) * self.duration

    def to_time_derivative(self, phase_derivative: np.ndarray, order: int) -> np.ndarray:
        """Convert d^k y / dx^k into d^k y / dt^k (k = ``order``)."""
        return phase_derivative * self.rate**order

    def step(self, x: float, dt: float, tracking_error: float = 0.0, alpha_error: float = 0.0) -> float:
        """Advance the phase by one control step with phase stopping (eq. 2.26).

        x_dot = -(1/T) / (1 + alpha_err * ||y_actual - y_desired||).

        Args:
            x: Current phase.
            dt: Control period in [s].
            tracking_error: Norm of the tracking error ||y_actual - y_desired|| (units of y).
            alpha_error: Gain alpha_err >= 0 (1 / units of y); 0 disables phase stopping.

        Returns:
            The next phase, never below 0.
        """
        positive("dt", dt)
        positive("alpha_error", alpha_error, allow_zero=True)
        positive("tracking_error", tracking_error, allow_zero=True)
        rate = self.rate / (1.0 + alpha_error * tracking_error)
        return max(0.0, float(x) + rate * dt)
