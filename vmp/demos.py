"""Demonstrations: validation, conversion to phase, and the weight regression (eq. 3.6-3.8).

A demonstration is a pair ``(t, y)`` with ``t`` (n_steps,) strictly increasing time stamps in
[s] and ``y`` (n_steps, n_dims) values. Each demonstration keeps its own time stamps and length;
its phase is x = 1 - (t - t_0) / (t_end - t_0), so it runs from 1 to 0 over its own duration.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt
import scipy.linalg

from vmp._validate import finite_array
from vmp.basis import Basis
from vmp.exceptions import DemonstrationError, ShapeError

Demonstration = tuple[npt.ArrayLike, npt.ArrayLike]


@dataclass(frozen=True)
class PhaseDemo:
    """A validated demonstration on its phase.

    Attributes:
        x: (n_steps,) phases from 1 down to 0.
        y: (n_steps, n_dims) values.
        duration: t_end - t_0 in [s].
    """

    x: np.ndarray
    y: np.ndarray
    duration: float


def to_phase(demos: Sequence[Demonstration], n_dims: int, value_name: str = "y") -> list[PhaseDemo]:
    """Validate demonstrations and convert their time stamps to phase.

    Args:
        demos: Non-empty list of ``(t, y)`` pairs; ``y`` of shape (n_steps, n_dims), or
            (n_steps,) when ``n_dims`` is 1.
        n_dims: Required number of dimensions.
        value_name: Name of the value array in error messages.

    Raises:
        DemonstrationError: Empty list, fewer than two samples, or time not strictly increasing.
        ShapeError: Wrong shapes or lengths.
        NonFiniteError: NaN or infinite entries.
    """
    if isinstance(demos, tuple) and len(demos) == 2 and np.ndim(np.asarray(demos[0])) == 1:
        raise DemonstrationError("demos must be a list of (t, y) pairs; wrap a single demo as [(t, y)]")
    if len(demos) == 0:
        raise DemonstrationError("demos must hold at least one (t, y) pair, got an empty list")
    result = []
    for i, demo in enumerate(demos):
        try:
            t_raw, y_raw = demo
        except (TypeError, ValueError) as error:
            raise DemonstrationError(f"demo {i} must be a (t, y) pair, got {type(demo).__name__}") from error
        t = finite_array(f"demo {i} t", t_raw, ndim=1)
        y = finite_array(f"demo {i} {value_name}", y_raw)
        if y.ndim == 1 and n_dims == 1:
            y = y[:, None]
        if y.ndim != 2 or y.shape[1] != n_dims:
            raise ShapeError(f"demo {i} {value_name} must have shape (n_steps, {n_dims}), got {y.shape}")
        if y.shape[0] != t.shape[0]:
            raise ShapeError(f"demo {i}: t has {t.shape[0]} samples but {value_name} has {y.shape[0]}")
        if t.shape[0] < 2:
            raise DemonstrationError(f"demo {i} must have at least 2 samples, got {t.shape[0]}")
        steps = np.diff(t)
        if np.any(steps <= 0):
            where = int(np.argmax(steps <= 0))
            raise DemonstrationError(
                f"demo {i} time stamps must be strictly increasing, got t[{where}]={t[where]} "
                f"then t[{where + 1}]={t[where + 1]}"
            )
        duration = float(t[-1] - t[0])
        result.append(PhaseDemo(x=1.0 - (t - t[0]) / duration, y=y, duration=duration))
    return result


def line_through_ends(demo: PhaseDemo) -> np.ndarray:
    """(n_steps, n_dims) straight line H_i(x) = g + (y_0 - g) x from the demo's start to its goal."""
    start, goal = demo.y[0], demo.y[-1]
    return goal[None, :] + (start - goal)[None, :] * demo.x[:, None]


def regress_weights(
    basis: Basis,
    x: np.ndarray,
    target: np.ndarray,
    regularization: float,
    pinned: npt.ArrayLike | None = None,
) -> np.ndarray:
    """Ridge regression w = (Psi^T Psi + lambda I)^-1 Psi^T target (eq. 3.7).

    Args:
        basis: Kernel basis with N kernels.
        x: (n_steps,) phases.
        target: (n_steps, n_dims) values to fit.
        regularization: lambda >= 0.
        pinned: Phases at which the fit is held at exactly zero, or None. With a VMP's target
            Y - H, which vanishes at the start and the goal, pinning (1, 0) makes f vanish there
            too, so the virtual via-points of eq. 3.9 are the start and goal themselves and the
            mean reproduces H + Psi w: the same least squares under those equality constraints.

    Returns:
        (N, n_dims) weights, one column per dimension.
    """
    psi = basis(x)  # (n, N)
    gram = psi.T @ psi + regularization * np.eye(basis.n_kernels)
    if pinned is None:
        return scipy.linalg.solve(gram, psi.T @ target, assume_a="pos")
    factor = scipy.linalg.cho_factor(gram)
    weights = scipy.linalg.cho_solve(factor, psi.T @ target)
    constraint = basis(np.atleast_1d(np.asarray(pinned, dtype=float)))  # (p, N)
    # w - G^-1 C^T (C G^-1 C^T)^-1 C w: the closest weights in the G-norm with C w = 0
    spread = scipy.linalg.cho_solve(factor, constraint.T)  # G^-1 C^T (N, p)
    return weights - spread @ np.linalg.solve(constraint @ spread, constraint @ weights)


def weight_statistics(weights: list[np.ndarray]) -> tuple[np.ndarray, np.ndarray]:
    """Empirical mean and covariance with 1/M (eq. 3.6) of per-demo (N, n_dims) weights.

    Returns:
        Mean (n_dims * N,) and covariance (n_dims * N, n_dims * N), dimension-major:
        entry d * N + i is kernel i of dimension d. One demo gives a zero covariance.
    """
    stacked = np.stack([w.T.ravel() for w in weights])  # (M, D N)
    mean = stacked.mean(axis=0)
    centred = stacked - mean
    return mean, centred.T @ centred / stacked.shape[0]
