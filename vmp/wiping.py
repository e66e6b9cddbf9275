"""Decomposition of a 3-D wiping demonstration into a leader and a follower (thesis sec. 5.1.1).

Fig. 5.2: the wiping motion is projected on the plane of its two highest-variance directions
(the third is the surface's business, not learned); a centred moving average over one stroke
period gives the discrete part, learned by the leader :class:`~vmp.vmp.VMP`; the residual's
frequency is found by FFT; the residual is cut into periods that are averaged to one, learned
by the follower :class:`~vmp.periodic.PeriodicVMP`. The motion is leader + follower in the
plane (eq. 5.2 with the plane's fixed axes), mapped back to 3-D. Changing the temporal factor
ratio between follower and leader changes the wiping pattern (fig. 5.3).

Choices the thesis leaves open:

* The moving average is a boxcar exactly one period wide (fractional end weights, so it
  cancels the stroke and its harmonics for any period); where the window would leave the
  record, the discrete part continues the least-squares line through its first (last) full
  window of values.
* The frequency comes from :func:`vmp.periodic.estimate_period`: the peak of the zero-padded
  FFT of the Hann-windowed residual, refined to sub-bin accuracy by parabolic interpolation of
  the log power around it, with a check against harmonics (a figure-eight's cross stroke runs
  at twice the frequency). With ``window=None`` a first estimate on the projected motion sets
  the window; the reported frequency is the one of the residual.
* Both primitives live in the plane coordinates (2-D); time t0 of the first sample is phase 1
  of the leader and phase 0 (start of a cycle) of the follower.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import numpy.typing as npt

from vmp._validate import count, finite_array, positive
from vmp.basis import CosineExponentialBasis
from vmp.exceptions import ConfigError, DemonstrationError, ShapeError
from vmp.periodic import PeriodicVMP, estimate_period
from vmp.vmp import VMP


@dataclass(eq=False)
class WipingDecomposition:
    """A wiping demonstration split into a discrete leader and a periodic follower.

    Attributes:
        t: (n,) demonstration times in [s].
        y: (n, 3) demonstrated positions in [m].
        origin: (3,) mean position in [m], the origin of the plane coordinates.
        basis: (2, 3) orthonormal in-plane axes u, v (highest variance first).
        normal: (3,) unit plane normal, (u, v, normal) right-handed, z component >= 0.
        coords: (n, 2) demonstration in plane coordinates [m].
        window: Width of the moving average in [s].
        frequency: Stroke frequency of the residual in [Hz].
        discrete_path: (n, 2) moving average of ``coords`` (the leader's training data).
        one_period: (m, 2) averaged residual over one period, at times ``k / frequency / m``.
        leader: 2-D VMP of the discrete path over the record's duration.
        follower: 2-D PeriodicVMP of ``one_period``.
        reproduction_error: RMS 3-D distance in [m] between :meth:`reproduce` and ``y`` at ``t``.
    """

    t: np.ndarray
    y: np.ndarray
    origin: np.ndarray
    basis: np.ndarray
    normal: np.ndarray
    coords: np.ndarray
    window: float
    frequency: float
    discrete_path: np.ndarray
    one_period: np.ndarray
    leader: VMP
    follower: PeriodicVMP
    reproduction_error: float = field(init=False)

    def __post_init__(self) -> None:
        error = self.reproduce(self.t) - self.y
        self.reproduction_error = float(np.sqrt(np.mean(np.sum(error**2, axis=1))))

    @property
    def period(self) -> float:
        """Stroke period 1 / frequency in [s]."""
        return 1.0 / self.frequency

    def discrete(self, t: npt.ArrayLike) -> np.ndarray:
        """(n, 3) leader mean in [m] at times t (n,) in [s]; it holds its goal after the record."""
        times = _times(t) - self.t[0]
        return self.origin + self.leader.mean(self.leader.phase.phase(times)) @ self.basis

    def pattern(self, t: npt.ArrayLike, ratio: float = 1.0) -> np.ndarray:
        """(n, 3) wiping motion in [m] at times t (n,) in [s] with a changed temporal factor ratio.

        The temporal factor ratio (TFR) is tau_f / tau_l (fig. 5.3), with each primitive's phase
        obeying tau dx/dt = a (eq. 5.3's canonical system): the leader runs as demonstrated and
        the follower's phase runs 1 / ``ratio`` times as fast, so ``ratio`` = 0.5 wipes twice as
        many strokes along the same path.

        Args:
            t: (n,) times in [s] on the demonstration's clock.
            ratio: tau_f / tau_l, > 0 (1 reproduces the demonstration).
        """
        times = _times(t)
        ratio = positive("ratio", ratio)
        stroke = self.follower.mean(self.follower.phase((times - self.t[0]) / ratio))
        return self.discrete(times) + stroke @ self.basis

    def reproduce(self, t: npt.ArrayLike) -> np.ndarray:
        """(n, 3) leader + follower in [m] at times t (n,) in [s] (``pattern`` with ratio 1)."""
        return self.pattern(t, 1.0)


def decompose(
    t: npt.ArrayLike, y: npt.ArrayLike, n_kernels: int = 20, window: float | None = None
) -> WipingDecomposition:
    """Split a 3-D wiping demonstration into a discrete leader and a periodic follower.

    Args:
        t: (n,) strictly increasing times in [s]; resampled uniformly inside (any sampling).
        y: (n, 3) positions in [m] covering at least two stroke periods.
        n_kernels: Kernels of each primitive per dimension (squared-exponential for the
            leader, cosine-exponential with h = (N / 2 pi)^2 for the follower).
        window: Width of the moving average in [s], at most half the record; None takes one
            stroke period estimated by FFT.

    Returns:
        The :class:`WipingDecomposition`.

    Raises:
        ShapeError: Wrong shapes or lengths.
        NonFiniteError: NaN or infinite entries.
        DemonstrationError: Time not strictly increasing, fewer than 16 samples, no periodic
            motion, or fewer than two full periods.
        ConfigError: ``n_kernels`` or ``window`` out of range.
    """
    t, y = _demo(t, y)
    n_kernels = count("n_kernels", n_kernels)
    duration = float(t[-1] - t[0])
    if window is not None:
        window = positive("window", window)
        if window > duration / 2:
            raise ConfigError(f"window must be at most half the record ({duration / 2:g} s), got {window!r}")
    grid = np.linspace(t[0], t[-1], t.size)
    step = float(grid[1] - grid[0])

    origin = y.mean(axis=0)
    _, _, axes = np.linalg.svd(y - origin, full_matrices=False)  # rows by decreasing variance
    basis = axes[:2].copy()
    normal = np.cross(basis[0], basis[1])
    if normal[2] < 0:
        basis[1], normal = -basis[1], -normal
    coords = (y - origin) @ basis.T  # (n, 2)
    uniform = np.column_stack([np.interp(grid, t, c) for c in coords.T])

    if window is None:
        window = min(estimate_period(grid, uniform), duration / 2)
    discrete = _moving_average(uniform, window / step)
    residual = uniform - discrete
    period = estimate_period(grid, residual)
    n_periods = int(np.floor(duration / period + 1e-9))
    if n_periods < 2:
        raise DemonstrationError(
            f"the demonstration holds {duration / period:.2f} periods of {period:.3g} s; need at least 2"
        )
    samples = max(16, round(period / step))
    phase_times = np.arange(samples) * period / samples
    cuts = t[0] + period * np.arange(n_periods)[:, None] + phase_times[None, :]  # (K, m)
    one_period = np.stack([np.interp(cuts, grid, c).mean(axis=0) for c in residual.T], axis=1)

    leader = VMP(2, n_kernels).fit([(grid, discrete)])
    follower = PeriodicVMP(CosineExponentialBasis(n_kernels, (n_kernels / (2.0 * np.pi)) ** 2))
    follower.fit([(phase_times, one_period)], period=period)
    return WipingDecomposition(
        t=t,
        y=y,
        origin=origin,
        basis=basis,
        normal=normal,
        coords=coords,
        window=float(window),
        frequency=1.0 / period,
        discrete_path=np.column_stack([np.interp(t, grid, c) for c in discrete.T]),
        one_period=one_period,
        leader=leader,
        follower=follower,
    )


def _moving_average(values: np.ndarray, width: float) -> np.ndarray:
    """(n, d) centred moving average of ``values`` (n, d) over ``width`` >= 1 samples (a float).

    A boxcar of exactly ``width`` samples: weight 1 inside, a fraction at both ends. Where the
    window leaves the data, the least-squares line through the first (last) full window of
    averages is continued.
    """
    half = 0.5 * max(width, 1.0)
    reach = int(np.ceil(half - 0.5))
    offsets = np.arange(-reach, reach + 1)
    weights = np.clip(half + 0.5 - np.abs(offsets), 0.0, 1.0)
    weights /= weights.sum()
    valid = np.stack([np.convolve(column, weights, mode="valid") for column in values.T], axis=1)
    span = min(2 * reach + 1, len(valid))
    inner = np.arange(span, dtype=float)
    head = np.polyfit(inner, valid[:span], 1)  # (2, d): slope, intercept
    tail = np.polyfit(inner, valid[-span:], 1)
    before = np.arange(-reach, 0, dtype=float)[:, None] * head[0] + head[1]
    after = np.arange(span, span + reach, dtype=float)[:, None] * tail[0] + tail[1]
    return np.concatenate([before, valid, after])


def _demo(t: npt.ArrayLike, y: npt.ArrayLike) -> tuple[np.ndarray, np.ndarray]:
    """Validated t (n,) and y (n, 3)."""
    times = finite_array("t", t, ndim=1)
    positions = finite_array("y", y, ndim=2)
    if positions.shape != (times.size, 3):
        raise ShapeError(f"y must have shape ({times.size}, 3) to match t, got {positions.shape}")
    if times.size < 16:
        raise DemonstrationError(f"a wiping demonstration needs at least 16 samples, got {times.size}")
    steps = np.diff(times)
    if np.any(steps <= 0):
        bad = int(np.argmax(steps <= 0))
        raise DemonstrationError(
            f"t must increase strictly, got t[{bad}]={times[bad]} then t[{bad + 1}]={times[bad + 1]}"
        )
    return times, positions


def _times(t: npt.ArrayLike) -> np.ndarray:
    """A finite scalar or 1-D array of times as a 1-D float array."""
    times = np.atleast_1d(finite_array("t", t))
    if times.ndim != 1:
        raise ShapeError(f"t must be a scalar or a 1-D array, got shape {times.shape}")
    return times
