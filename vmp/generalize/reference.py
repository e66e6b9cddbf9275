"""Calibration references: what a learned generalizer must beat to have learned anything.

- :class:`NearestDemonstration` answers the weights of the training demonstration whose query is
  nearest (in standardised units, as every regressor measures queries): it shows how much of a
  task is solved by remembering the demonstrations.
- :class:`ZeroWeights` answers zero shape weights, the elementary trajectory alone (a straight
  line for a linear elementary trajectory): it shows how much of a task needs no demonstration.

Both are :class:`~vmp.generalize.regression.PointRegressor`: a one-component mixture whose
variance is the one given, so the experiments' sample columns treat them like GPR and SVR.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from vmp.generalize.regression import PointRegressor


class NearestDemonstration(PointRegressor):
    """The weights of the nearest training query (Euclidean distance in standardised units).

    Args:
        variance: Variance of every MP parameter around the copied weights (>= 0).
    """

    kind = "nearest"

    def __init__(self, variance: float = 0.01) -> None:
        super().__init__(variance)
        self._x = np.zeros((0, 0))
        self._w = np.zeros((0, 0))

    def _config(self) -> dict[str, Any]:
        return {"variance": self.variance}

    def _fit_scaled(self, x: np.ndarray, weights: np.ndarray) -> None:
        self._x, self._w = x, weights

    def _mean(self, x: np.ndarray) -> np.ndarray:
        squared = ((x[:, None, :] - self._x[None, :, :]) ** 2).sum(axis=2)  # (m, n)
        return np.asarray(self._w[np.argmin(squared, axis=1)])

    def _arrays(self) -> dict[str, np.ndarray]:
        return {"x": self._x, "w": self._w}

    def _restore(self, arrays: dict[str, np.ndarray]) -> None:
        self._x, self._w = arrays["x"], arrays["w"]


class ZeroWeights(PointRegressor):
    """Zero shape weights for every query: the elementary trajectory through start and goal.

    Args:
        variance: Variance of every MP parameter around zero (>= 0).
    """

    kind = "zero_weights"

    def _config(self) -> dict[str, Any]:
        return {"variance": self.variance}

    def _fit_scaled(self, x: np.ndarray, weights: np.ndarray) -> None:
        return None  # nothing to learn: fit() has recorded the number of weights

    def _mean(self, x: np.ndarray) -> np.ndarray:
        return np.zeros((len(x), int(self.n_outputs or 0)))

    def _arrays(self) -> dict[str, np.ndarray]:
        return {}

    def _restore(self, arrays: dict[str, np.ndarray]) -> None:
        return None
