"""Dynamic Movement Primitives (Ijspeert et al. 2003, Schaal 2003; thesis sec. 2.1.3).

A DMP is a critically damped spring pulled towards a moving attractor a(x):

    tau^2 y_dd = K (a(x) - y) - D tau y_d,        tau x_d = -alpha_x x,

with the duration tau in [s] and the exponential canonical system x(t) = exp(-alpha_x t / tau)
running from 1 towards 0. ``alpha_x = -ln(final_phase)``, so x(tau) = final_phase (0.01 by
default). For the classic DMP (eq. 2.12) a(x) = g + (g - y0) f(x) x / K; the bio-inspired DMP
(:mod:`vmp.baselines.bio_dmp`) uses another attractor. The forcing term f(x) is a kernel-sum
normalised regression (eq. 2.14) learned by locally weighted regression (eq. 2.17-2.22).
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from typing import NamedTuple, TypeVar

import numpy as np
import numpy.typing as npt

from vmp._validate import finite_array, phases, positive, vector
from vmp.basis import Basis
from vmp.demos import to_phase
from vmp.exceptions import ConfigError, DemonstrationError, NotFittedError
from vmp.lwr import DmpBasis, IncrementalLWR

INTEGRATORS: tuple[str, ...] = ("euler", "rk4")
_Primitive = TypeVar("_Primitive", bound="DynamicalPrimitive")


class Rollout(NamedTuple):
    """An integrated motion. Attributes: t (n,) times in [s], x (n,) phases, y (n, n_dims)
    positions, yd (n, n_dims) velocities in [1/s], ydd (n, n_dims) accelerations in [1/s^2]."""

    t: np.ndarray
    x: np.ndarray
    y: np.ndarray
    yd: np.ndarray
    ydd: np.ndarray


class DmpState(NamedTuple):
    """State for :meth:`DynamicalPrimitive.step`: phase x, (n_dims,) position y and velocity yd."""

    x: float
    y: np.ndarray
    yd: np.ndarray


def _advance(
    y: np.ndarray,
    yd: np.ndarray,
    attractor: tuple[np.ndarray, ...],
    h: float,
    c: float,
    d: float,
    method: str,
) -> tuple[np.ndarray, np.ndarray]:
    """One step of y_dd = c (a - y) - d y_d with a at the step's start, middle and end."""
    a0, a_mid, a1 = attractor
    if method == "euler":  # semi-implicit (symplectic) Euler
        yd = yd + h * (c * (a0 - y) - d * yd)
        return y + h * yd, yd
    k1 = c * (a0 - y) - d * yd
    y2, v2 = y + 0.5 * h * yd, yd + 0.5 * h * k1
    k2 = c * (a_mid - y2) - d * v2
    y3, v3 = y + 0.5 * h * v2, yd + 0.5 * h * k2
    k3 = c * (a_mid - y3) - d * v3
    y4, v4 = y + h * v3, yd + h * k3
    k4 = c * (a1 - y4) - d * v4
    return y + h / 6.0 * (yd + 2.0 * v2 + 2.0 * v3 + v4), yd + h / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4)


def _check_integrator(integrator: str) -> str:
    if integrator not in INTEGRATORS:
        raise ConfigError(f"integrator must be one of {list(INTEGRATORS)}, got {integrator!r}")
    return integrator


class DynamicalPrimitive(ABC):
    """Spring-damper primitive with a learned moving attractor; shared by DMP and BioDMP.

    Args:
        n_dims: Number of dimensions of y.
        n_kernels: Kernels of the default :class:`DmpBasis` (50 if neither this nor ``basis``).
        basis: Kernels psi(x) of the forcing term instead of the default; give it or n_kernels.
        stiffness: K > 0 (dimensionless, time is scaled by tau).
        damping: D > 0; the default pair K = 156.25, D = 25 is critically damped (D = 2 sqrt K).
        final_phase: x(tau) in (0, 1); sets alpha_x = -ln(final_phase).
    """

    def __init__(
        self,
        n_dims: int,
        n_kernels: int | None = None,
        *,
        basis: Basis | None = None,
        stiffness: float = 156.25,
        damping: float = 25.0,
        final_phase: float = 0.01,
    ) -> None:
        if not isinstance(n_dims, (int, np.integer)) or n_dims < 1:
            raise ConfigError(f"n_dims must be an integer >= 1, got {n_dims!r}")
        if basis is not None and n_kernels is not None:
            raise ConfigError(f"give either basis or n_kernels, not both; got {basis!r} and {n_kernels!r}")
        if not 0.0 < float(final_phase) < 1.0:
            raise ConfigError(f"final_phase must lie in (0, 1), got {final_phase!r}")
        self.n_dims = int(n_dims)
        self.final_phase = float(final_phase)
        self.basis = basis or DmpBasis(50 if n_kernels is None else n_kernels, self.final_phase)
        self.stiffness = positive("stiffness", stiffness)
        self.damping = positive("damping", damping)
        self.alpha_x = -float(np.log(self.final_phase))
        self._lwr: IncrementalLWR | None = None
        self._tau = 1.0
        self._start = np.zeros(self.n_dims)
        self._goal = np.zeros(self.n_dims)

    @abstractmethod
    def _forcing_target(self, x: np.ndarray, y: np.ndarray, yd: np.ndarray, ydd: np.ndarray) -> np.ndarray:
        """(n, n_dims) values of f(x) that make the system follow the demonstration."""

    @abstractmethod
    def _attractor(self, x: np.ndarray) -> np.ndarray:
        """(n, n_dims) attractor a(x) of the spring at the phases ``x``."""

    def fit(self: _Primitive, t: npt.ArrayLike, y: npt.ArrayLike) -> _Primitive:
        """Learn from one demonstration; start, goal and duration become the demonstrated ones.

        Velocities and accelerations are finite differences (np.gradient) on the time stamps.

        Args:
            t: (n_steps,) strictly increasing time stamps in [s], n_steps >= 2.
            y: (n_steps, n_dims) positions ((n_steps,) when n_dims is 1).

        Returns:
            self.
        """
        demo = to_phase([(t, y)], self.n_dims)[0]
        times = np.asarray(t, dtype=float)
        times = times - times[0]
        yd = np.gradient(demo.y, times, axis=0)
        ydd = np.gradient(yd, times, axis=0)
        self._tau, self._start, self._goal = demo.duration, demo.y[0].copy(), demo.y[-1].copy()
        x = self.phase(times)
        lwr = IncrementalLWR(self.basis, self.n_dims)
        lwr.update(x, self._forcing_target(x, demo.y, yd, ydd))
        self._lwr = lwr
        return self

    def _fitted(self) -> IncrementalLWR:
        if self._lwr is None:
            raise NotFittedError(f"{type(self).__name__} is not fitted; call fit(t, y) first")
        return self._lwr

    @property
    def weights(self) -> np.ndarray:
        """(n_kernels, n_dims) forcing-term weights."""
        return self._fitted().weights

    @property
    def start(self) -> np.ndarray:
        """(n_dims,) start y0."""
        return self._start.copy()

    @property
    def goal(self) -> np.ndarray:
        """(n_dims,) goal g."""
        return self._goal.copy()

    @property
    def duration(self) -> float:
        """Temporal scaling tau in [s]; doubling it runs the same path at half speed."""
        return self._tau

    @duration.setter
    def duration(self, value: float) -> None:
        self._fitted()
        self._tau = positive("duration", value)

    def set_start(self, y0: npt.ArrayLike) -> None:
        """Move the start to ``y0`` (n_dims,)."""
        self._fitted()
        self._start = vector("start", y0, self.n_dims)

    def set_goal(self, g: npt.ArrayLike) -> None:
        """Move the goal to ``g`` (n_dims,)."""
        self._fitted()
        self._goal = vector("goal", g, self.n_dims)

    def phase(self, t: npt.ArrayLike) -> np.ndarray:
        """(n,) phases x = exp(-alpha_x t / tau) of the times ``t`` >= 0 in [s]."""
        return np.exp(-self.alpha_x * np.atleast_1d(finite_array("t", t)) / self._tau)

    def forcing(self, x: npt.ArrayLike) -> np.ndarray:
        """(n, n_dims) learned f(x) (eq. 2.14), held at its x = final_phase value below it."""
        return self._fitted().predict(np.clip(phases("x", x), self.final_phase, 1.0))

    def _gains(self) -> tuple[float, float]:
        """c = K / tau^2 in [1/s^2] and d = D / tau in [1/s] of y_dd = c (a - y) - d y_d."""
        return self.stiffness / self._tau**2, self.damping / self._tau

    def rollout(self, t: int | npt.ArrayLike = 200, integrator: str = "rk4") -> Rollout:
        """Integrate open loop from rest at the start.

        Args:
            t: Number of samples >= 2 over [0, duration], or (n,) strictly increasing times in
                [s] (t[0] is the start; later times than the duration let the spring settle).
            integrator: "rk4" or "euler" (semi-implicit), one step per sample interval.

        Returns:
            The :class:`Rollout` on those times.
        """
        self._fitted()
        method = _check_integrator(integrator)
        if np.ndim(t) == 0:
            if not isinstance(t, (int, np.integer)) or t < 2:
                raise ConfigError(f"t must be an integer number of samples >= 2 or an array, got {t!r}")
            times = np.linspace(0.0, self._tau, int(t))
        else:
            times = finite_array("t", t, ndim=1)
            if times.size < 2:
                raise ConfigError(f"t must hold at least 2 times, got {times.size}")
            if np.any(np.diff(times) <= 0):
                i = int(np.argmax(np.diff(times) <= 0))
                raise ConfigError(f"t must be strictly increasing, got t[{i}]={times[i]} then {times[i + 1]}")
        elapsed = times - times[0]
        h = np.diff(elapsed)
        x = self.phase(elapsed)
        a = self._attractor(x)  # (n, n_dims)
        a_mid = self._attractor(self.phase(elapsed[:-1] + 0.5 * h))  # (n - 1, n_dims)
        c, d = self._gains()
        y, yd = np.empty_like(a), np.zeros_like(a)
        y[0] = self._start
        for i in range(h.size):
            y[i + 1], yd[i + 1] = _advance(y[i], yd[i], (a[i], a_mid[i], a[i + 1]), h[i], c, d, method)
        return Rollout(times, x, y, yd, c * (a - y) - d * yd)

    def initial_state(self) -> DmpState:
        """State at rest at the start, x = 1."""
        self._fitted()
        return DmpState(1.0, self._start.copy(), np.zeros(self.n_dims))

    def step(
        self,
        state: DmpState,
        dt: float,
        y_actual: npt.ArrayLike | None = None,
        alpha_error: float = 0.0,
        integrator: str = "rk4",
    ) -> DmpState:
        """Advance one control period, with phase stopping (eq. 2.26) when ``y_actual`` is given.

        The phase follows tau x_d = -alpha_x x / (1 + alpha_error ||y_actual - y||), integrated
        exactly over the step (the error is held), so x_next = x exp(-alpha_x dt / (tau (1 + ...))).

        Args:
            state: Current DMP state (y is the planned, not the measured position).
            dt: Control period in [s].
            y_actual: (n_dims,) measured position, or None for open loop.
            alpha_error: Gain alpha_err >= 0 in [1 / units of y]; 0 disables phase stopping.
            integrator: "rk4" or "euler" for the transformation system.

        Returns:
            The next state.
        """
        self._fitted()
        method = _check_integrator(integrator)
        h = positive("dt", dt)
        gain = positive("alpha_error", alpha_error, allow_zero=True)
        x = float(phases("state.x", state.x)[0])
        y, yd = vector("state.y", state.y, self.n_dims), vector("state.yd", state.yd, self.n_dims)
        slowdown = 1.0
        if y_actual is not None:
            slowdown += gain * float(np.linalg.norm(vector("y_actual", y_actual, self.n_dims) - y))
        xs = x * np.exp(-self.alpha_x / (self._tau * slowdown) * np.array([0.0, 0.5 * h, h]))
        a = self._attractor(xs)
        c, d = self._gains()
        y_next, yd_next = _advance(y, yd, (a[0], a[1], a[2]), h, c, d, method)
        return DmpState(float(xs[2]), y_next, yd_next)


class DMP(DynamicalPrimitive):
    """Classic DMP (eq. 2.12): tau v_d = K (g - y) - D v + (g - y0) f(x) x, tau y_d = v.

    f is learned from f_target (eq. 2.16), which divides by g - y0: a demonstration whose goal
    is close to its start gives a huge f, and a small goal change then distorts or mirrors the
    motion (thesis fig. 2.2); :class:`~vmp.baselines.bio_dmp.BioDMP` does not have this problem.
    """

    def _forcing_target(self, x: np.ndarray, y: np.ndarray, yd: np.ndarray, ydd: np.ndarray) -> np.ndarray:
        amplitude = self._goal - self._start  # (n_dims,)
        tiny = 1e-12 * (1.0 + np.ptp(y, axis=0))
        if np.any(np.abs(amplitude) <= tiny):
            dim = int(np.argmax(np.abs(amplitude) <= tiny))
            raise DemonstrationError(
                f"DMP cannot learn dimension {dim}: its goal equals its start "
                f"(g - y0 = {amplitude[dim]:.3g}) and f_target (eq. 2.16) divides by g - y0; use BioDMP"
            )
        tau, k, d = self._tau, self.stiffness, self.damping
        spring = k * (self._goal - y) - d * tau * yd  # (n, n_dims)
        return (tau**2 * ydd - spring) / (amplitude * x[:, None])

    def _attractor(self, x: np.ndarray) -> np.ndarray:
        scale = (self._goal - self._start) / self.stiffness  # (n_dims,)
        return self._goal + scale * self.forcing(x) * x[:, None]
