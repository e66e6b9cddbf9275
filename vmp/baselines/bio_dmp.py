"""Bio-inspired DMP (Hoffmann et al. 2009; thesis eq. 2.23).

Two elastic fields instead of a scaled forcing term:

    tau v_d = x K (f(x) + y0 - y) + (1 - x) K (g - y) - D v,    tau y_d = v,

i.e. a spring towards the attractor a(x) = x (y0 + f(x)) + (1 - x) g. f(x) is the offset of
the moving attractor from the start, learned from one demonstration. Nothing is divided by
g - y0, so a demonstration with its goal at its start (a figure eight) is learned without
trouble, and moving the goal by delta moves the attractor by only (1 - x) delta.
"""

from __future__ import annotations

import numpy as np

from vmp.baselines.dmp import DynamicalPrimitive


class BioDMP(DynamicalPrimitive):
    """Bio-inspired DMP with the API of :class:`~vmp.baselines.dmp.DMP` (same constructor).

    The target offset solves eq. 2.23 for f on the demonstration (v = tau y_d):

        f_target = (tau^2 y_dd + D tau y_d - (1 - x) K (g - y)) / (x K) + y - y0.
    """

    def _forcing_target(self, x: np.ndarray, y: np.ndarray, yd: np.ndarray, ydd: np.ndarray) -> np.ndarray:
        tau, k, d = self._tau, self.stiffness, self.damping
        goal_field = (1.0 - x)[:, None] * k * (self._goal - y)  # (n, n_dims)
        return (tau**2 * ydd + d * tau * yd - goal_field) / (k * x[:, None]) + y - self._start

    def _attractor(self, x: np.ndarray) -> np.ndarray:
        return x[:, None] * (self._start + self.forcing(x)) + (1.0 - x)[:, None] * self._goal
