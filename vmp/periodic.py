"""Periodic VMP (thesis eq. 5.5): y(x) = g + r f(x), f(x) = psi(x)^T w on an angle phase.

The phase is an angle that increases without end, x(t) = x0 + 2 pi t / period (the linear
canonical system tau x_dot = a), so one period of the motion is 2 pi in phase and ``period``
seconds in time. f uses cosine-exponential kernels (eq. 5.4); like a discrete VMP the weights
follow a Gaussian, here over the stacked weights of all dimensions (dimension-major, full
covariance across dimensions). Anchor g, amplitude r, period and phase offset x0 can be
changed after fitting; via-points condition the weight distribution (eq. 3.19).
"""

from __future__ import annotations

import json
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt

from vmp import gaussian
from vmp._validate import finite_array, positive, vector
from vmp.basis import CosineExponentialBasis, basis_from_dict
from vmp.exceptions import (
    ConfigError,
    DemonstrationError,
    NotFittedError,
    SerializationError,
    ShapeError,
    ViaPointError,
)
from vmp.viapoint import ViaPoint

_VERSION = 1
_ARRAYS = ("anchor", "amplitude", "prior_mean", "prior_cov", "mean", "cov")
Demo = tuple[npt.ArrayLike, npt.ArrayLike]
# Kernel width 1/sqrt(h) equal to the centre spacing 2 pi / N (as SquaredExponentialBasis does);
# the basis's own default h = 2.5 N is about half as wide and misses ~6% of a 3-harmonic motion.
DEFAULT_BASIS = CosineExponentialBasis(20, (20 / (2.0 * np.pi)) ** 2)


def _demo(t: npt.ArrayLike, y: npt.ArrayLike, name: str) -> tuple[np.ndarray, np.ndarray]:
    """Validate one demonstration; returns t (n_steps,) and y (n_steps, n_dims)."""
    t = finite_array(f"{name} t", t, ndim=1)
    y = finite_array(f"{name} y", y)
    y = y[:, None] if y.ndim == 1 else y
    if y.ndim != 2 or y.shape[0] != t.size:
        raise ShapeError(f"{name} y must have shape ({t.size}, n_dims) to match t, got {y.shape}")
    if t.size < 2:
        raise DemonstrationError(f"{name} must hold at least 2 samples, got {t.size}")
    if np.any(np.diff(t) <= 0):
        bad = int(np.argmax(np.diff(t) <= 0))
        raise DemonstrationError(f"{name} t must increase strictly, got t[{bad}]={t[bad]} >= t[{bad + 1}]")
    return t, y


def estimate_period(t: npt.ArrayLike, y: npt.ArrayLike) -> float:
    """Estimate the period of a (drifting, noisy) periodic signal by FFT.

    The signal is resampled on a uniform grid and its linear trend removed; the dominant
    frequency of at least one cycle per record is found in the zero-padded spectrum of the
    Hann-windowed residual (power summed over dimensions) and refined by parabolic
    interpolation of the log power. When a dimension moves at twice the base frequency (a
    figure-eight), that harmonic may dominate: among 1, 2 and 3 times the FFT period, the
    shortest lag whose autocorrelation is within 0.05 of the best one is returned.

    Args:
        t: (n_steps,) strictly increasing times in [s]; the data should span two or more periods.
        y: (n_steps,) or (n_steps, n_dims) signal.

    Returns:
        The period in [s].
    """
    t, y = _demo(t, y, "signal")
    n, duration = t.size, t[-1] - t[0]
    grid = np.linspace(t[0], t[-1], n)
    trend = np.column_stack([np.ones(n), grid - grid.mean()])  # (n, 2)
    res = np.column_stack([np.interp(grid, t, column) for column in y.T])
    res = res - trend @ np.linalg.lstsq(trend, res, rcond=None)[0]  # (n, n_dims)
    n_fft = 8 * (1 << int(np.ceil(np.log2(n))))
    power = (np.abs(np.fft.rfft(res * np.hanning(n)[:, None], n_fft, axis=0)) ** 2).sum(axis=1)
    low = int(np.ceil(n_fft / (n - 1)))  # bin of one cycle per record
    if power.size < low + 3 or np.max(np.abs(res)) <= 1e-12 * (1.0 + np.max(np.abs(y))):
        raise DemonstrationError(f"signal shows no periodic motion ({n} samples over {duration} s)")
    k = low + int(np.argmax(power[low:-1]))
    a, b, c = np.log(power[k - 1 : k + 2] + 1e-300)
    shift = 0.5 * (a - c) / (a - 2.0 * b + c) if a - 2.0 * b + c < 0 else 0.0
    base = n_fft * (grid[1] - grid[0]) / (k + shift)
    candidates = [m * base for m in (1, 2, 3) if m * base <= 2.0 * duration / 3.0] or [base]

    def correlation(lag: float) -> float:
        keep = grid + lag <= grid[-1]
        moved = np.column_stack([np.interp(grid[keep] + lag, grid, column) for column in res.T])
        return float(np.sum(res[keep] * moved) / np.sqrt(np.sum(res[keep] ** 2) * np.sum(moved**2)))

    scores = np.array([correlation(lag) for lag in candidates])
    return float(candidates[int(np.argmax(scores >= scores.max() - 0.05))])


@dataclass
class _Fit:
    """Learned and adjustable state; ``mean``, ``cov`` are the prior conditioned on via-points."""

    period: float  # [s]
    phase_offset: float  # [rad]
    anchor: np.ndarray  # (n_dims,)
    amplitude: np.ndarray  # (n_dims,)
    prior_mean: np.ndarray  # (n_dims N,)
    prior_cov: np.ndarray  # (n_dims N, n_dims N)
    mean: np.ndarray
    cov: np.ndarray


class PeriodicVMP:
    """Probabilistic periodic movement primitive y(x) = g + r psi(x)^T w, w ~ N(mu, Sigma).

    Via-points: :class:`ViaPoint` keeps its phase in [0, 1], so here ``ViaPoint.x`` is the
    fraction of the cycle (angle 2 pi x; 0 and 1 are the same point); the constraint holds in
    every period. Via-points are positions in y: they stay met when g or r change afterwards.
    Phase derivatives on a via-point are not supported.

    Attributes:
        basis: Cosine-exponential kernels; centres spread over [0, 2 pi). Default
            :data:`DEFAULT_BASIS` (20 kernels, h = (20 / 2 pi)^2).
        ridge: Ridge factor lambda >= 0 of the weight regression.
        observation_noise: Variance Sigma_f added to every dimension of the output, in units
            of y squared (0: one demonstration gives zero std).
        estimated_period: Period in [s] estimated by the last fit, None if it was given.
    """

    def __init__(
        self, basis: CosineExponentialBasis | None = None, ridge: float = 1e-6, observation_noise: float = 0.0
    ) -> None:
        if basis is not None and not isinstance(basis, CosineExponentialBasis):
            raise ConfigError(f"basis must be a CosineExponentialBasis, got {type(basis).__name__}")
        self.basis = basis or DEFAULT_BASIS
        self.ridge = positive("ridge", ridge, allow_zero=True)
        self.observation_noise = positive("observation_noise", observation_noise, allow_zero=True)
        self.estimated_period: float | None = None
        self._via_points: tuple[ViaPoint, ...] = ()
        self._state: _Fit | None = None

    @property
    def via_points(self) -> tuple[ViaPoint, ...]:
        """Via-points in insertion order."""
        return self._via_points

    @property
    def n_dims(self) -> int:
        """Number of dimensions of y."""
        return int(self._fitted().anchor.size)

    @property
    def period(self) -> float:
        """Duration of one period in [s]."""
        return self._fitted().period

    @property
    def phase_offset(self) -> float:
        """Phase x0 in [rad] at t = 0."""
        return self._fitted().phase_offset

    @property
    def anchor(self) -> np.ndarray:
        """(n_dims,) anchor g."""
        return self._fitted().anchor.copy()

    @property
    def amplitude(self) -> np.ndarray:
        """(n_dims,) amplitude r."""
        return self._fitted().amplitude.copy()

    def fit(self, demos: Sequence[Demo], period: float | None = None) -> PeriodicVMP:
        """Learn the weight distribution from demonstrations; resets g, r, x0 and via-points.

        Each demonstration starts at phase 0 (the start of a cycle) and may hold any number
        of periods. g is the mean of all samples, r = 1, x0 = 0; each demo's weights are the
        ridge regression of y - g on Psi; mu and Sigma are their mean and 1/M covariance.

        Args:
            demos: M pairs (t, y): t (n_steps,) increasing times in [s], y (n_steps, n_dims).
            period: Period in [s]; None estimates it (duration-weighted mean of
                :func:`estimate_period` over the demos).

        Returns:
            self.
        """
        pairs = isinstance(demos, (list, tuple)) and all(isinstance(d, (list, tuple)) for d in demos)
        if not pairs or not demos or any(len(d) != 2 for d in demos):
            raise DemonstrationError(f"demos must be a non-empty list of (t, y) pairs, got {demos!r:.80}")
        data = [_demo(t, y, f"demo {i}") for i, (t, y) in enumerate(demos)]
        n_dims = data[0][1].shape[1]
        for i, (_, y) in enumerate(data):
            if y.shape[1] != n_dims:
                raise ShapeError(f"demo {i} has {y.shape[1]} dimensions, demo 0 has {n_dims}")
        if period is None:
            spans = np.array([t[-1] - t[0] for t, _ in data])
            period = float(np.dot(spans, [estimate_period(t, y) for t, y in data]) / spans.sum())
            self.estimated_period = period
        else:
            period = positive("period", period)
            self.estimated_period = None
        anchor = np.concatenate([y for _, y in data]).mean(axis=0)
        eye = self.ridge * np.eye(self.basis.n_kernels)
        weights = []
        for t, y in data:
            psi = self.basis(2.0 * np.pi * (t - t[0]) / period)  # (n_steps, N)
            w = np.linalg.solve(psi.T @ psi + eye, psi.T @ (y - anchor))  # (N, n_dims)
            weights.append(w.T.ravel())  # dimension-major
        stacked = np.array(weights)  # (M, n_dims N)
        mean = stacked.mean(axis=0)
        cov = (stacked - mean).T @ (stacked - mean) / len(weights)
        self._via_points = ()
        self._state = _Fit(period, 0.0, anchor, np.ones(n_dims), mean, cov, mean, cov)
        return self

    def set_anchor(self, g: npt.ArrayLike) -> None:
        """Move the anchor g, (n_dims,) in units of y; via-points stay met."""
        self._replan(vector("anchor g", g, self.n_dims), self.amplitude, self.via_points)

    def set_amplitude(self, r: npt.ArrayLike) -> None:
        """Scale the motion around g by r >= 0, a scalar or (n_dims,); via-points stay met."""
        r = finite_array("amplitude r", r)
        r = np.full(self.n_dims, float(r)) if r.ndim == 0 else vector("amplitude r", r, self.n_dims)
        if np.any(r < 0):
            raise ConfigError(f"amplitude r must be >= 0, got {r.tolist()}")
        self._replan(self.anchor, r, self.via_points)

    def set_period(self, period: float) -> None:
        """Set the speed: the duration of one period in [s], > 0."""
        self._fitted().period = positive("period", period)

    def set_phase_offset(self, x0: float) -> None:
        """Set the phase x0 in [rad] at t = 0."""
        self._fitted().phase_offset = float(vector("phase offset x0", x0, 1)[0])

    def add_via_point(self, point: ViaPoint) -> None:
        """Condition the weights so y passes through ``point.y`` at angle 2 pi ``point.x``.

        A via-point at the same cycle position replaces the previous one.

        Raises:
            ViaPointError: If the distribution has no variance there (one demonstration).
        """
        if not isinstance(point, ViaPoint):
            raise ViaPointError(f"via-point must be a ViaPoint, got {type(point).__name__}")
        if point.n_dims != self.n_dims:
            raise ShapeError(f"via-point y must have {self.n_dims} dimensions, got {point.n_dims}")
        if point.phase_velocity is not None or point.phase_acceleration is not None:
            raise ViaPointError("periodic via-points constrain y only, not its phase derivatives")
        kept = [p for p in self.via_points if not _same_place(p.x, point.x)]
        self._replan(self.anchor, self.amplitude, [*kept, point])

    def remove_via_point(self, x: float) -> None:
        """Remove the via-point at cycle fraction ``x`` in [0, 1]."""
        where = float(vector("via-point x", x, 1)[0])
        kept = [p for p in self.via_points if not _same_place(p.x, where)]
        if len(kept) == len(self.via_points):
            raise ViaPointError(f"no via-point at x={x}; via-points at {[p.x for p in self.via_points]}")
        self._replan(self.anchor, self.amplitude, kept)

    def clear_via_points(self) -> None:
        """Remove every via-point."""
        self._replan(self.anchor, self.amplitude, ())

    def phase(self, t: npt.ArrayLike) -> np.ndarray:
        """(n,) phases x0 + 2 pi t / period in [rad] of the times ``t`` (n,) in [s]."""
        return self.phase_offset + 2.0 * np.pi * _line("t", t) / self.period

    def mean(self, x: npt.ArrayLike, order: int = 0) -> np.ndarray:
        """(n, n_dims) mean of y or of its ``order``-th derivative w.r.t. the phase x (n,) [rad]."""
        state, psi = self._fitted(), self.basis(_line("x", x), order)  # (n, N)
        f = psi @ state.mean.reshape(self.n_dims, -1).T  # (n, n_dims)
        return (state.anchor if order == 0 else 0.0) + state.amplitude * f

    def mean_at_time(self, t: npt.ArrayLike, order: int = 0) -> np.ndarray:
        """(n, n_dims) mean of y or of its ``order``-th time derivative at times t (n,) [s]."""
        return self.mean(self.phase(t), order) * (2.0 * np.pi / self.period) ** order

    def std(self, x: npt.ArrayLike) -> np.ndarray:
        """(n, n_dims) standard deviation of y at the phases x (n,) [rad], Sigma_f included."""
        state, psi = self._fitted(), self.basis(_line("x", x))  # (n, N)
        dims = np.arange(self.n_dims)
        blocks = state.cov.reshape(self.n_dims, psi.shape[1], self.n_dims, -1)[dims, :, dims]  # (D, N, N)
        var = np.einsum("ni,dij,nj->nd", psi, blocks, psi) * state.amplitude**2
        return np.sqrt(np.clip(var + self.observation_noise, 0.0, None))

    def sample(self, x: npt.ArrayLike, n: int, rng: np.random.Generator) -> np.ndarray:
        """(n, len(x), n_dims) trajectories at phases x [rad] from sampled weights (no Sigma_f)."""
        if not isinstance(n, (int, np.integer)) or n < 1:
            raise ConfigError(f"number of samples n must be an integer >= 1, got {n!r}")
        if not isinstance(rng, np.random.Generator):
            raise ConfigError(f"rng must be a numpy.random.Generator, got {type(rng).__name__}")
        state, psi = self._fitted(), self.basis(_line("x", x))  # (m, N)
        w = gaussian.sample(state.mean, state.cov, int(n), rng).reshape(n, self.n_dims, -1)
        return state.anchor + state.amplitude * np.einsum("mk,sdk->smd", psi, w)

    def to_dict(self) -> dict[str, Any]:
        """Plain-dict form (lists of floats, exact round trip) read by :meth:`from_dict`."""
        state = self._fitted()
        data: dict[str, Any] = {key: getattr(state, key).tolist() for key in _ARRAYS}
        data.update(version=_VERSION, basis=self.basis.to_dict(), ridge=self.ridge)
        data.update(observation_noise=self.observation_noise, estimated_period=self.estimated_period)
        data.update(period=state.period, phase_offset=state.phase_offset)
        data["via_points"] = [p.to_dict() for p in self.via_points]
        return data

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> PeriodicVMP:
        """Rebuild a model written by :meth:`to_dict`."""
        if data.get("version") != _VERSION:
            raise SerializationError(f"version must be {_VERSION}, got {data.get('version')!r}")
        try:
            basis = basis_from_dict(data["basis"])
            model = cls(basis, data["ridge"], data["observation_noise"])  # type: ignore[arg-type]
            estimated = data["estimated_period"]
            model.estimated_period = None if estimated is None else positive("estimated_period", estimated)
            model._via_points = tuple(ViaPoint.from_dict(p) for p in data["via_points"])
            arrays = {key: np.array(data[key], dtype=float) for key in _ARRAYS}
            state = _Fit(positive("period", data["period"]), float(data["phase_offset"]), **arrays)
        except (KeyError, TypeError, ValueError) as error:
            raise SerializationError(f"stored periodic VMP is incomplete or malformed: {error!r}") from error
        size = state.anchor.size * basis.n_kernels
        shapes = [a.shape for a in (state.amplitude, state.prior_mean, state.mean)]
        shapes += [a.shape for a in (state.prior_cov, state.cov)]
        if shapes != [(state.anchor.size,), (size,), (size,), (size, size), (size, size)]:
            raise SerializationError(f"stored arrays have shapes {shapes}, inconsistent with {size} weights")
        model._state = state
        return model

    def save(self, path: str | Path) -> None:
        """Write the model to ``path`` as .npz: arrays plus the rest as a JSON string."""
        data = self.to_dict()
        arrays: dict[str, Any] = {key: np.array(data.pop(key), dtype=float) for key in _ARRAYS}
        with open(path, "wb") as handle:
            np.savez(handle, config=np.array(json.dumps(data)), **arrays)

    @classmethod
    def load(cls, path: str | Path) -> PeriodicVMP:
        """Read a model written by :meth:`save` (no pickle)."""
        try:
            stored = np.load(path, allow_pickle=False)
        except ValueError as error:  # not a numpy file
            raise SerializationError(f"{path} is not an .npz file: {error}") from error
        if not isinstance(stored, np.lib.npyio.NpzFile) or "config" not in stored:
            raise SerializationError(f"{path} holds no periodic VMP config")
        with stored:
            data = json.loads(str(stored["config"]))
            data.update({key: stored[key].tolist() for key in _ARRAYS if key in stored})
        return cls.from_dict(data)

    def _fitted(self) -> _Fit:
        if self._state is None:
            raise NotFittedError("PeriodicVMP is not fitted: call fit(demos) first")
        return self._state

    def _replan(self, anchor: np.ndarray, amplitude: np.ndarray, points: Sequence[ViaPoint]) -> None:
        """Condition the prior on all ``points`` at once; commit only if that succeeds."""
        state = self._fitted()
        mean, cov = state.prior_mean, state.prior_cov
        if points:
            psi = self.basis(2.0 * np.pi * np.array([p.x for p in points]))  # (k, N)
            observation = np.concatenate([np.kron(np.diag(amplitude), row[None, :]) for row in psi])
            value = np.concatenate([p.y - anchor for p in points])  # (k n_dims,)
            noise = np.concatenate([np.asarray(p.sigma) ** 2 for p in points])
            mean, cov = gaussian.condition(mean, cov, observation, value, noise)
        state.anchor, state.amplitude, state.mean, state.cov = anchor, amplitude, mean, cov
        self._via_points = tuple(points)


def _line(name: str, value: npt.ArrayLike) -> np.ndarray:
    """A finite scalar or 1-D array as a 1-D float array."""
    array = np.atleast_1d(finite_array(name, value))
    if array.ndim != 1:
        raise ShapeError(f"{name} must be a scalar or a 1-D array, got shape {array.shape}")
    return array


def _same_place(a: float, b: float) -> bool:
    """True when cycle fractions ``a`` and ``b`` are the same point of the cycle (0 == 1)."""
    gap = abs(a - b) % 1.0
    return min(gap, 1.0 - gap) < 1e-12
