"""Force coupling term c(s) over the wiped surface (thesis eq. 5.6-5.9).

The coupled VMP is y(x) = h(x) + f(x) + c(s) (eq. 5.7): c(s) is a position offset along the
surface normal, a function of the 2-D position s of the tool projected onto the surface (the
board's frame, where the follower's wiping pattern is learned). It is a normalised kernel
regression (eq. 5.8)

    c(s) = sum_i psi_i(s) w_i / sum_i psi_i(s),    psi_i(s) = exp(-h ||s - s_i||_2)   (eq. 5.9)

with the s_i on a regular 2-D grid and, as printed in eq. 5.9, the exponential of the Euclidean
distance (not of its square). Each w_i is learned incrementally during the wiping by the
locally weighted regression of eq. 2.19-2.22: a :class:`vmp.lwr.IncrementalLWR` over the 2-D
:class:`SurfaceKernels` defined here.

The training target at s is the normal offset that was executed there, c(s) + u, with u the
force controller's offset on top of the coupled trajectory (as Gams et al. 2010 re-learn the
executed, force-modified trajectory). Over the periods c takes over what the controller had to
correct, and u tends to zero: the surface's shape becomes feed-forward.

The caller composes the command: y = h(x) + f(x) + (c(s) + u) n, with n the surface normal.
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

from vmp._validate import count, finite_array, positive
from vmp.exceptions import ConfigError, ShapeError
from vmp.lwr import IncrementalLWR


class SurfaceKernels:
    """Exponential-distance kernels psi_i(s) = exp(-h ||s - s_i||_2) (eq. 5.9) over 2-D points.

    Args:
        centres: (N, 2) kernel centres s_i [m].
        h: Normalisation factor [1/m], > 0.
    """

    def __init__(self, centres: np.ndarray, h: float) -> None:
        self.centres, self.h = np.asarray(centres, dtype=float), positive("h", h)

    @property
    def n_kernels(self) -> int:
        """Number of kernels N."""
        return int(self.centres.shape[0])

    def __call__(self, s: np.ndarray) -> np.ndarray:
        """(m, N) activations of (2,) or (m, 2) points s [m]."""
        points = _points(s)
        distance = np.linalg.norm(points[:, None, :] - self.centres[None, :, :], axis=2)  # (m, N)
        return np.exp(-self.h * distance)


class ForceCoupling:
    """Incrementally learned normal offset c(s) on a 2-D grid of exponential kernels.

    Args:
        low: (2,) lower corner of the grid in the surface frame [m].
        high: (2,) upper corner [m]; each component > the one in ``low``.
        n_per_axis: Kernels per axis, an int for both or (n_x, n_y), each >= 2.
        h: The kernels' normalisation factor h of eq. 5.9 [1/m]; None picks 2 / (the larger grid
            spacing), so a kernel's neighbour centre sees exp(-2) of its peak.
        prior: Initial kernel mass 1 / P_0 >= 0 (see :class:`vmp.lwr.IncrementalLWR`): 0 makes
            every w_i the exact psi-weighted mean of its targets (eq. 2.18); the thesis's
            P_0 = 1 is prior 1, which shrinks little-visited weights towards zero offset.

    Example:
        >>> coupling = ForceCoupling(low=(-0.2, -0.2), high=(0.2, 0.2), n_per_axis=13)
        >>> offset = coupling(s) + u          # commanded normal offset at s [m]
        >>> coupling.update(s, u)             # learn from the controller's offset u
    """

    def __init__(
        self,
        low: npt.ArrayLike,
        high: npt.ArrayLike,
        n_per_axis: int | tuple[int, int] = 10,
        h: float | None = None,
        prior: float = 0.0,
    ) -> None:
        low_, high_ = _point("low", low), _point("high", high)
        if np.any(high_ <= low_):
            raise ConfigError(f"high must exceed low in both axes, got low={low_}, high={high_}")
        counts = (n_per_axis, n_per_axis) if isinstance(n_per_axis, (int, np.integer)) else n_per_axis
        if len(counts) != 2:
            raise ShapeError(f"n_per_axis must be an int or a pair (n_x, n_y), got {n_per_axis!r}")
        n_x, n_y = (count("n_per_axis", n, minimum=2) for n in counts)
        grid_x, grid_y = np.linspace(low_[0], high_[0], n_x), np.linspace(low_[1], high_[1], n_y)
        self.centres = np.stack(np.meshgrid(grid_x, grid_y, indexing="ij"), axis=-1).reshape(-1, 2)
        spacing = max(grid_x[1] - grid_x[0], grid_y[1] - grid_y[0])
        self.h = 2.0 / spacing if h is None else positive("h", h)
        self._kernels = SurfaceKernels(self.centres, self.h)
        self._lwr = IncrementalLWR(self._kernels, n_dims=1, prior=prior)

    @property
    def n_kernels(self) -> int:
        """Number of kernels N = n_x * n_y."""
        return int(self.centres.shape[0])

    @property
    def weights(self) -> np.ndarray:
        """(N,) copy of the kernel weights w_i [m]."""
        return self._lwr.weights[:, 0]

    @property
    def kernel_mass(self) -> np.ndarray:
        """(N,) accumulated activations 1 / P_i = prior + sum_t psi_i(s_t) (eq. 2.20)."""
        return self._lwr.kernel_mass

    def kernels(self, s: npt.ArrayLike) -> np.ndarray:
        """(m, N) activations psi_i(s) = exp(-h ||s - s_i||_2) (eq. 5.9) of (2,) or (m, 2) s [m]."""
        return self._kernels(np.asarray(s, dtype=float))

    def __call__(self, s: npt.ArrayLike) -> np.ndarray:
        """Offsets c(s) along the surface normal [m] (eq. 5.8).

        Args:
            s: (2,) or (m, 2) surface positions [m].

        Returns:
            (m,) offsets; 0 where every kernel has underflowed (far outside the grid).
        """
        return self._lwr.predict(_points(s))[:, 0]

    def update(self, s: npt.ArrayLike, controller_offset: npt.ArrayLike) -> None:
        """Learn from the force controller's offsets u at surface positions s (eq. 2.19-2.22).

        The target at s is the executed offset f = c(s) + u (c before this update). Each kernel
        accumulates its mass S_i += psi_i(s) (1 / P_i of eq. 2.20-2.21) and moves its weight by
        w_i += psi_i(s) (f - w_i) / S_i (eq. 2.22). A batch applies the rule to all samples at
        once, which after any sequence of batches still gives w_i = the psi-weighted mean of
        all targets (eq. 2.18, with ``prior`` 0).

        Args:
            s: (2,) or (m, 2) surface positions [m].
            controller_offset: Scalar or (m,) offsets u [m] the force controller added at s.
        """
        points = _points(s)
        u = np.atleast_1d(finite_array("controller_offset", controller_offset))
        if u.shape != (points.shape[0],):
            raise ShapeError(
                f"controller_offset must be a scalar or shape ({points.shape[0]},) for "
                f"{points.shape[0]} positions, got {u.shape}"
            )
        self._lwr.update(points, self(points) + u)  # the executed offset c(s) + u is the target


def _point(name: str, value: npt.ArrayLike) -> np.ndarray:
    array = finite_array(name, value)
    if array.shape != (2,):
        raise ShapeError(f"{name} must have shape (2,), got {array.shape}")
    return array


def _points(s: npt.ArrayLike) -> np.ndarray:
    """(m, 2) surface positions from (2,) or (m, 2)."""
    points = finite_array("s", s)
    points = points[None, :] if points.ndim == 1 else points
    if points.ndim != 2 or points.shape[1] != 2:
        raise ShapeError(f"s must have shape (2,) or (m, 2), got {np.shape(s)}")
    return points
