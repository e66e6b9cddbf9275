"""Elementary trajectories h(x) through the virtual via-points (thesis sec. 3.2.2).

An elementary trajectory is linear in its inputs: with the knot phases fixed,

    h^(r)(x) = B_r(x) @ u + c_r(x)        r = 0, 1, 2 (value, d/dx, d2/dx2)

where ``u`` (n_inputs, n_dims) holds the virtual via-point values h_k = y_k - f(x_k) (one row
per knot) and, where a knot fixes them, the phase derivatives h'_k and h''_k; ``c_r`` collects
what does not depend on the via-points (reference slopes, the demonstrated elementary
trajectory). The VMP uses this linearity to meet every via-point exactly in one linear solve.

Three kinds, as in the thesis, plus the zero trajectory that turns a VMP into a ProMP:

* :class:`LinearElementary` - constant-velocity line segments (eq. 3.10-3.12).
* :class:`MinJerkElementary` - quintic segments (eq. 3.16-3.18) with matched boundary
  velocity and acceleration, solved in a local parameter s in [0, 1] per segment.
* :class:`OptimizedElementary` - the A-norm trajectory optimisation (eq. 3.13-3.15) solved as
  one KKT system on a phase grid.
* :class:`ZeroElementary` - h = 0 (a VMP trained and used with h = 0 is a ProMP).

Also here: :func:`minimum_jerk`, the rest-to-rest progress 10 s^3 - 15 s^4 + 6 s^5 and its
derivatives, the one place the polynomial is written for the engine, the studio and the data
generators.
"""

from __future__ import annotations

import itertools
from abc import ABC, abstractmethod
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt
import scipy.interpolate
import scipy.sparse
import scipy.sparse.linalg

from vmp.exceptions import ConfigError, ViaPointError

ELEMENTARY_KINDS: tuple[str, ...] = ("linear", "minjerk", "optimized", "zero")
_MERGE_TOLERANCE = 1e-9


@dataclass(frozen=True)
class Knot:
    """One virtual via-point of the elementary trajectory.

    Attributes:
        x: Phase of the knot.
        velocity: (n_dims,) phase velocity h'(x) if the knot fixes it as an input, else None.
        acceleration: (n_dims,) phase acceleration h''(x) if fixed as an input, else None.
        reference_velocity: (n_dims,) h'(x) to use when ``velocity`` is not an input.
        reference_acceleration: (n_dims,) h''(x) to use when ``acceleration`` is not an input.
    """

    x: float
    velocity: bool = False
    acceleration: bool = False
    reference_velocity: np.ndarray | None = None
    reference_acceleration: np.ndarray | None = None


class Elementary(ABC):
    """Elementary trajectory through knots at fixed phases (sorted from x = 1 down to x = 0).

    Inputs ``u`` are ordered: one value row per knot (in knot order), then for each knot
    that fixes them its velocity row and its acceleration row (see :meth:`input_layout`).
    """

    kind: str = ""
    supports_derivatives: bool = False

    def __init__(self, knots: list[Knot], n_dims: int) -> None:
        self.knots = sorted(knots, key=lambda knot: -knot.x)
        xs = [knot.x for knot in self.knots]
        if len(set(xs)) != len(xs):
            raise ViaPointError(f"elementary knots must have distinct phases, got {xs}")
        if not self.supports_derivatives and any(k.velocity or k.acceleration for k in self.knots):
            raise ConfigError(
                f"the {self.kind!r} elementary trajectory cannot fix velocities or accelerations "
                "at via-points; use 'minjerk' or 'optimized'"
            )
        self.n_dims = n_dims
        self.x_knots = np.array(xs, dtype=float)

    def input_layout(self) -> list[tuple[str, int]]:
        """(kind, knot index) of every input row: ('value', k), ('velocity', k), ('acceleration', k)."""
        layout: list[tuple[str, int]] = [("value", k) for k in range(len(self.knots))]
        for k, knot in enumerate(self.knots):
            if knot.velocity:
                layout.append(("velocity", k))
            if knot.acceleration:
                layout.append(("acceleration", k))
        return layout

    @property
    def n_inputs(self) -> int:
        """Number of input rows in ``u``."""
        return len(self.input_layout())

    @abstractmethod
    def design(self, x: np.ndarray, order: int = 0) -> tuple[np.ndarray, np.ndarray]:
        """Return B_r(x) (n, n_inputs) and c_r(x) (n, n_dims) for derivative order r."""


class ZeroElementary(Elementary):
    """h(x) = 0 everywhere; takes no knots."""

    kind = "zero"

    def __init__(self, knots: list[Knot], n_dims: int) -> None:
        if knots:
            raise ConfigError("the 'zero' elementary trajectory takes no knots")
        super().__init__([], n_dims)

    def design(self, x: np.ndarray, order: int = 0) -> tuple[np.ndarray, np.ndarray]:
        return np.zeros((x.size, 0)), np.zeros((x.size, self.n_dims))


class _Segmented(Elementary):
    """Shared segment lookup for piecewise elementary trajectories."""

    def __init__(self, knots: list[Knot], n_dims: int) -> None:
        super().__init__(knots, n_dims)
        if len(self.knots) < 2 or self.x_knots[0] != 1.0 or self.x_knots[-1] != 0.0:
            raise ConfigError(f"{self.kind!r} needs knots at x = 1 and x = 0, got {self.x_knots.tolist()}")

    def _segments(self, x: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Segment index k (between knots k and k+1), local parameter s and segment length."""
        if len(self.knots) == 2:  # start and goal only: x = 1 - s on one segment of length 1
            return np.zeros(x.size, dtype=np.intp), 1.0 - x, np.ones(x.size)
        # knots descend; segment k spans [x_{k+1}, x_k]
        k = np.clip(np.searchsorted(-self.x_knots, -x, side="right") - 1, 0, len(self.knots) - 2)
        length = self.x_knots[k] - self.x_knots[k + 1]
        s = (self.x_knots[k] - x) / length
        return k, s, length


class LinearElementary(_Segmented):
    """Constant-velocity line segments between adjacent knots (eq. 3.10-3.12)."""

    kind = "linear"

    def design(self, x: np.ndarray, order: int = 0) -> tuple[np.ndarray, np.ndarray]:
        k, s, length = self._segments(x)
        rows = np.arange(x.size)
        b = np.zeros((x.size, len(self.knots)))
        if order == 0:
            b[rows, k] = 1.0 - s
            b[rows, k + 1] = s
        elif order == 1:  # dh/dx = (h_k - h_{k+1}) / length
            b[rows, k] = 1.0 / length
            b[rows, k + 1] = -1.0 / length
        return b, np.zeros((x.size, self.n_dims))


# Quintic Hermite basis on s in [0, 1] for p0, p0', p0'', p1, p1', p1'': coefficients of 1, s, ..., s^5
# (rows: basis function), and those of their first and second derivatives in s.
_HERMITE_0 = np.array(
    [
        [1, 0, 0, -10, 15, -6],
        [0, 1, 0, -6, 8, -3],
        [0, 0, 0.5, -1.5, 1.5, -0.5],
        [0, 0, 0, 10, -15, 6],
        [0, 0, 0, -4, 7, -3],
        [0, 0, 0, 0.5, -1, 0.5],
    ]
)
_HERMITE = [_HERMITE_0]
for _ in range(2):
    _HERMITE.append(np.hstack([_HERMITE[-1][:, 1:] * np.arange(1, 6), np.zeros((6, 1))]))
_DEGREES = np.arange(6)  # the powers of s, for a few phases


class MinJerkElementary(_Segmented):
    """Minimum-jerk quintic segments (eq. 3.16-3.18).

    Each segment [x_{k+1}, x_k] is a quintic in the local parameter s = (x_k - x) / L,
    L = x_k - x_{k+1}, fixed by value, velocity and acceleration at both ends. Knots that do not
    fix their derivatives as inputs take the reference ones given with the knot.
    """

    kind = "minjerk"
    supports_derivatives = True

    def __init__(self, knots: list[Knot], n_dims: int) -> None:
        super().__init__(knots, n_dims)
        for knot in self.knots:
            for name, given in (("velocity", knot.velocity), ("acceleration", knot.acceleration)):
                if not given and getattr(knot, f"reference_{name}") is None:
                    raise ConfigError(f"minjerk knot at x={knot.x} needs a reference {name}")
        rows = {entry: i for i, entry in enumerate(self.input_layout())}
        lengths = -np.diff(self.x_knots)  # (K - 1,) segment lengths L
        # Per segment: the six Hermite data (p0, p0', p0'', p1, p1', p1'') in the local parameter
        # as map (6, n_inputs) @ u + constant (6, n_dims); dp/ds = -L h'(x), d2p/ds2 = L^2 h''(x).
        maps = np.zeros((lengths.size, 6, self.n_inputs))
        constants = np.zeros((lengths.size, 6, n_dims))
        for segment, length in enumerate(lengths):
            for end, offset in ((0, 0), (1, 3)):
                k = segment + end
                knot = self.knots[k]
                maps[segment, offset, rows[("value", k)]] = 1.0
                for derivative, name, scale in ((1, "velocity", -length), (2, "acceleration", length**2)):
                    if getattr(knot, name):
                        maps[segment, offset + derivative, rows[(name, k)]] = scale
                    else:
                        constants[segment, offset + derivative] = scale * getattr(knot, f"reference_{name}")
        self._joined = np.concatenate([maps, constants], axis=2)  # (S, 6, M + D): [B | c] of the Hermite data
        self._lengths = lengths
        self._polynomials: dict[int, np.ndarray] = {}
        self._split = maps.shape[2]

    def _polynomial(self, order: int) -> np.ndarray:
        """(S, 6, M + D): [B_r | c_r](x) = powers(s) @ this[k], the Hermite basis folded in (d/dx = -1/L d/ds)."""
        polynomial = self._polynomials.get(order)
        if polynomial is None:
            scale = (-1.0 / self._lengths[:, None, None]) ** order
            polynomial = self._polynomials[order] = scale * (_HERMITE[order].T @ self._joined)
        return polynomial

    def design(self, x: np.ndarray, order: int = 0) -> tuple[np.ndarray, np.ndarray]:
        polynomials = self._polynomial(order)
        if len(self.knots) == 2:  # start and goal only: one segment, s = 1 - x
            out = _powers(1.0 - x) @ polynomials[0]
            return out[:, : self._split], out[:, self._split :]
        out = np.empty((x.size, polynomials.shape[2]))
        for segment, rows, local in self._pieces(x):
            out[rows] = _powers(local) @ polynomials[segment]
        return out[:, : self._split], out[:, self._split :]

    def _pieces(self, x: np.ndarray) -> list[tuple[int, slice | np.ndarray, np.ndarray]]:
        """(segment k, its rows of x, their local parameter s) for every segment x reaches.

        A phase at an inner knot x_k belongs to segment k (where s = 0), as in :meth:`_segments`.
        Phases from start to goal (a trajectory's grid) take one slice per segment.
        """
        if x.size > 1 and np.all(x[1:] <= x[:-1]):
            edges = [*np.searchsorted(-x, -self.x_knots[:-1], side="left").tolist(), x.size]
            edges[0] = 0
            pieces: list[tuple[int, slice | np.ndarray, np.ndarray]] = []
            for k, (start, end) in enumerate(itertools.pairwise(edges)):
                if end > start:
                    local = (self.x_knots[k] - x[start:end]) / (self.x_knots[k] - self.x_knots[k + 1])
                    pieces.append((k, slice(start, end), local))
            return pieces
        segment, s, _ = self._segments(x)
        return [
            (j, rows, s[rows]) for j in np.unique(segment).tolist() for rows in [np.flatnonzero(segment == j)]
        ]


def _powers(s: np.ndarray) -> np.ndarray:
    """(n, 6): 1, s, ..., s^5; for many s built row by row (contiguous products, not pow)."""
    if s.size <= 16:
        return s[:, None] ** _DEGREES
    powers = np.empty((6, s.size))
    powers[0] = 1.0
    powers[1] = s
    for degree in range(2, 6):
        np.multiply(powers[degree - 1], s, out=powers[degree])
    return powers.T


class OptimizedElementary(_Segmented):
    """Trajectory optimisation min ||H_D - H||_A^2 under the via-point constraints (eq. 3.13-3.15).

    A = K^T K with K the order-p finite-difference operator on a phase grid (knots inserted in
    the grid, rows weighted by the local spacing so the sum approximates an integral). Order 1
    gives exactly the piecewise line; order 2 (default) gives the smooth turns of fig. 3.4.
    The grid solution is interpolated by a spline of degree 2p - 1, the continuous minimiser's
    degree, so h and its derivatives are defined at every phase and the knots are met exactly.

    Args:
        knots: The knots (velocity constraints allowed, acceleration constraints not).
        n_dims: Number of dimensions.
        demonstrated: Callable giving H_D at (n,) phases as (n, n_dims).
        order: Finite-difference order p in {1, 2, 3}.
        n_grid: Number of grid points before the knots are inserted (>= 2 p + 2).
    """

    kind = "optimized"
    supports_derivatives = True

    def __init__(
        self,
        knots: list[Knot],
        n_dims: int,
        demonstrated: Callable[[np.ndarray], np.ndarray],
        order: int = 2,
        n_grid: int = 201,
    ) -> None:
        super().__init__(knots, n_dims)
        if order not in (1, 2, 3):
            raise ConfigError(f"optimized elementary order must be 1, 2 or 3, got {order!r}")
        if n_grid < 2 * order + 2:
            raise ConfigError(f"optimized elementary n_grid must be >= {2 * order + 2}, got {n_grid}")
        if any(knot.acceleration for knot in self.knots):
            raise ConfigError("the 'optimized' elementary trajectory cannot fix accelerations")
        # A knot replaces its nearest grid point, so no interval is shorter than half the
        # spacing (unless two knots are that close): short intervals make A ill-conditioned.
        grid = np.linspace(0.0, 1.0, n_grid)
        nearest = np.abs(grid[:, None] - self.x_knots[None, :]).argmin(axis=0)
        taken = np.zeros(n_grid, dtype=bool)
        taken[nearest] = True
        grid = np.unique(np.concatenate([grid[~taken], self.x_knots]))  # ascending
        degree = 2 * order - 1
        operator = self._difference_operator(grid, order)
        a = (operator.T @ operator).tocsc()  # banded (n_grid, n_grid)
        layout = self.input_layout()
        index = {float(x): i for i, x in enumerate(grid)}
        constraints = np.zeros((len(layout), grid.size))
        for row, (name, k) in enumerate(layout):
            if name == "value":
                constraints[row, index[float(self.x_knots[k])]] = 1.0
            else:  # the slope of the interpolating spline at the knot, linear in the grid values
                slope = scipy.interpolate.make_interp_spline(grid, np.eye(grid.size), k=degree).derivative(1)
                constraints[row] = slope(self.x_knots[k])
        h_demo = np.asarray(demonstrated(grid), dtype=float)
        n, m = grid.size, len(layout)
        scale = abs(a).max()  # balances the constraint rows against A (same solution H)
        c = scipy.sparse.csr_matrix(scale * constraints)
        kkt = scipy.sparse.bmat([[a, c.T], [c, None]], format="csc")
        rhs = np.zeros((n + m, m + n_dims))
        rhs[n:, :m] = scale * np.eye(m)
        rhs[:n, m:] = a @ h_demo
        solution = scipy.sparse.linalg.splu(kkt).solve(rhs)[:n]  # (n_grid, m + n_dims) = [P | q]
        self._spline = scipy.interpolate.make_interp_spline(grid, solution, k=degree)
        self._n_inputs = m

    @staticmethod
    def _difference_operator(grid: np.ndarray, order: int) -> scipy.sparse.csr_matrix:
        """Weighted order-p divided differences approximating d^p/dx^p on a nonuniform grid.

        Returns:
            (n_grid - p, n_grid) sparse operator K; the weights make ||K h||^2 approximate
            the integral of (h^(p))^2.
        """
        operator = scipy.sparse.identity(grid.size, format="csr")
        for p in range(1, order + 1):
            span = grid[p:] - grid[:-p]
            operator = scipy.sparse.diags(p / span) @ (operator[1:] - operator[:-1])
        return scipy.sparse.diags(np.sqrt((grid[order:] - grid[:-order]) / order)) @ operator

    def design(self, x: np.ndarray, order: int = 0) -> tuple[np.ndarray, np.ndarray]:
        values = self._spline(x, nu=order) if order else self._spline(x)
        return values[:, : self._n_inputs], values[:, self._n_inputs :]


_MINIMUM_JERK = (
    np.array([0.0, 0.0, 0.0, 10.0, -15.0, 6.0]),
    np.array([0.0, 0.0, 30.0, -60.0, 30.0]),
    np.array([0.0, 60.0, -180.0, 120.0]),
    np.array([60.0, -360.0, 360.0]),
)


def minimum_jerk(s: npt.ArrayLike, order: int = 0) -> np.ndarray:
    """Minimum-jerk rest-to-rest progress p(s) = 10 s^3 - 15 s^4 + 6 s^5, or its derivatives.

    ``s`` is clipped to [0, 1]: p is 0 before the start and 1 after the end, its derivatives 0
    there (rest). p(0) = 0, p(1) = 1, p' and p'' vanish at both ends.

    Args:
        s: Progress parameter, any shape (e.g. t / duration).
        order: 0 for p, 1, 2 or 3 for the derivative d^order p / ds^order.

    Returns:
        Array of the shape of ``s``.

    Raises:
        ConfigError: ``order`` is not 0, 1, 2 or 3.
    """
    if order not in (0, 1, 2, 3):
        raise ConfigError(f"minimum_jerk order must be 0, 1, 2 or 3, got {order!r}")
    raw = np.asarray(s, dtype=float)
    inside = (raw >= 0.0) & (raw <= 1.0)
    u = np.clip(raw, 0.0, 1.0)
    coefficients = _MINIMUM_JERK[order]
    value = np.sum(coefficients * u[..., None] ** np.arange(coefficients.size), axis=-1)
    return np.asarray(value if order == 0 else np.where(inside, value, 0.0), dtype=float)


def check_kind(kind: str) -> str:
    """Return ``kind`` if it names an elementary trajectory, else raise ConfigError."""
    if kind not in ELEMENTARY_KINDS:
        raise ConfigError(f"elementary must be one of {list(ELEMENTARY_KINDS)}, got {kind!r}")
    return kind
