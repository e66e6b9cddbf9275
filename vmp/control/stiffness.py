"""The adaptive strategy (thesis fig. 5.11 right): abnormal score -> mode -> PID gains.

:class:`AbnormalScore` turns the force predictive model's scores (sec. 5.2.2) into the mode;
:class:`StiffnessSchedule` turns the mode into the gains (sec. 5.2.1, eq. 5.10-5.11).

Abnormal score. The thesis: "The logarithm of this probability is called score, and its
integral is called abnormal score. The integral avoids the reaction to short disturbances".
Integrated from the start of the task, the score would drift with time and could never be
compared with one threshold, nor recover after a disturbance (fig. 5.14 recovers), so here the
integral runs over a sliding horizon T: A(t) = integral from t - T to t of s(tau) dtau (rectangle
rule). As the thesis names it, A is the integral of the log-probability itself: low is abnormal,
and A < threshold switches to the adaptive mode. A score is a log density, so one force spike
scores arbitrarily low; an optional ``floor`` clips each score from below, which bounds what a
short disturbance contributes (floor times its duration) - our addition, off by default.

Stiffness. Two modes, chosen at every control step:

- normal (no disturbance): K_p(t) = min(K_p(t_0) + beta_p (t - t_0), K_p,max)   (eq. 5.10)
- adaptive (disturbance):  K_p(t) = max(K_p(t_0) - alpha_p (t - t_0), 0)       (eq. 5.11)

with t_0 the time the controller last switched into the current mode. K_p(t_0) is the stiffness
at that moment, so a switch in the middle of a ramp continues from the current value (no jump);
this is what the printed K_p(t_0) implies. The thesis adjusts K_d and K_i "in the same way": here
they are scaled by the same factor K_p / K_p,max, which equals linear ramps of their own with
rates beta_p K_d,max / K_p,max (and so on). Other controllers of the same diagram (the tool
alignment PID, the impedance controller) are scaled by :attr:`StiffnessSchedule.factor` too.

Zero stiffness (:attr:`StiffnessSchedule.compliant`) means gravity compensation only: the
controller must command the joint torques tau = g(q) and nothing else - impedance force F_m,
force-PID velocity v_f and alignment velocity v_r all vanish because every gain is zero. Reset the
PID integrators while compliant, or the stale integral returns as soon as the stiffness rises.
"""

from __future__ import annotations

import math
from collections import deque
from typing import Literal, NamedTuple

import numpy as np
import numpy.typing as npt

from vmp._validate import choice, finite_array, positive
from vmp.exceptions import ConfigError, NonFiniteError, ShapeError

Mode = Literal["normal", "adaptive"]
MODES: tuple[str, ...] = ("normal", "adaptive")


_TIME_TOLERANCE = 1e-9


class AbnormalScore:
    """Streaming abnormal score A(t): the score integrated over the last ``horizon`` seconds.

    Args:
        threshold: A below this value is abnormal [score * s]; -inf never alarms.
        horizon: Integration horizon T > 0 [s].
        floor: Lower clip of each score before integrating, or None for none.

    Example:
        >>> detector = AbnormalScore.from_normal(normal_scores, dt=0.01, horizon=0.5, margin=5.0)
        >>> detector.update(model.score(velocity_window, force_window), dt)
        >>> kp, kd, ki = schedule.step(dt, detector.mode)
    """

    def __init__(self, threshold: float, horizon: float, floor: float | None = None) -> None:
        try:
            self.threshold = float(threshold)
        except (TypeError, ValueError) as error:
            raise ConfigError(f"threshold must be a number, got {threshold!r}") from error
        if math.isnan(self.threshold):
            raise ConfigError(f"threshold must be a number (-inf never alarms), got {threshold!r}")
        self.horizon = positive("horizon", horizon)
        self.floor = None if floor is None else float(finite_array("floor", floor, ndim=0))
        self._samples: deque[tuple[float, float]] = deque()  # (score * dt, dt), oldest first
        self._elapsed, self._value = 0.0, 0.0

    @classmethod
    def from_normal(
        cls, scores: npt.ArrayLike, dt: float, horizon: float, margin: float, floor: float | None = None
    ) -> AbnormalScore:
        """A detector whose threshold is the lowest A over normal scores minus ``margin``.

        Args:
            scores: (n,) scores of a normal run at a constant step; n * dt >= horizon.
            dt: Time step [s].
            horizon: Integration horizon T [s].
            margin: Distance >= 0 of the threshold below the lowest normal A [score * s].
            floor: As in the constructor.
        """
        values = cls(-math.inf, horizon, floor).run(scores, dt)
        ready = values[np.arange(1, values.size + 1) * dt >= horizon - _TIME_TOLERANCE]
        if ready.size == 0:
            raise ShapeError(f"scores must span the horizon {horizon} s, got {values.size} steps of {dt} s")
        return cls(float(ready.min()) - positive("margin", margin, allow_zero=True), horizon, floor)

    @property
    def value(self) -> float:
        """The current abnormal score A [score * s]."""
        return self._value

    @property
    def ready(self) -> bool:
        """True once a whole horizon of scores has been integrated; never abnormal before."""
        return self._elapsed >= self.horizon - _TIME_TOLERANCE

    @property
    def abnormal(self) -> bool:
        """True when the horizon is filled and A < threshold."""
        return self.ready and self.value < self.threshold

    @property
    def mode(self) -> Mode:
        """The controller mode this asks for: "adaptive" when abnormal, else "normal"."""
        return "adaptive" if self.abnormal else "normal"

    def update(self, score: float, dt: float) -> float:
        """Integrate one score over the step dt > 0 [s] and return the new A.

        A score of -inf (a window of zero probability) is allowed; NaN and +inf raise.
        """
        try:
            value = float(np.asarray(score, dtype=float))
        except (TypeError, ValueError) as error:
            raise ShapeError(f"score must be one number, got {score!r}") from error
        if math.isnan(value) or value == math.inf:
            raise NonFiniteError(f"score must be a number below +inf, got {score!r}")
        step = positive("dt", dt)
        if self.floor is not None:
            value = max(value, self.floor)
        self._samples.append((value * step, step))
        self._elapsed += step
        duration = math.fsum(d for _, d in self._samples)
        while duration > self.horizon + _TIME_TOLERANCE:
            duration -= self._samples.popleft()[1]
        self._value = math.fsum(c for c, _ in self._samples)
        return self._value

    def run(self, scores: npt.ArrayLike, dt: float) -> np.ndarray:
        """(n,) A after each of the (n,) scores, continuing from the current state."""
        array = np.asarray(scores, dtype=float)
        if array.ndim != 1:
            raise ShapeError(f"scores must have shape (n,), got {array.shape}")
        return np.array([self.update(s, dt) for s in array])

    def reset(self) -> None:
        """Forget all scores (e.g. when a new task starts)."""
        self._samples.clear()
        self._elapsed, self._value = 0.0, 0.0


class Gains(NamedTuple):
    """PID gains at one control step, in the units of the maxima given to the schedule."""

    kp: float
    kd: float
    ki: float


class StiffnessSchedule:
    """Time-based linear ramps of the PID gains between zero and their maxima.

    Args:
        kp_max: K_p,max > 0, the stiffness of the normal mode (e.g. [N/m], or [1/s] for a PID
            that outputs a velocity from a force error scaled to [m]).
        kd_max: K_d,max >= 0, the derivative gain at full stiffness.
        ki_max: K_i,max >= 0, the integral gain at full stiffness.
        rise_rate: beta_p > 0 of eq. 5.10 [K_p units / s].
        fall_rate: alpha_p > 0 of eq. 5.11 [K_p units / s].
        initial: K_p at time 0 in [0, kp_max]; None starts at kp_max (the thesis starts every
            task with a stiff controller).
        mode: The mode at time 0, "normal" or "adaptive"; time 0 is its t_0.

    Example:
        >>> schedule = StiffnessSchedule(500.0, 20.0, 5.0, rise_rate=250.0, fall_rate=2000.0)
        >>> kp, kd, ki = schedule.step(0.01, "adaptive" if detector.abnormal else "normal")
    """

    def __init__(
        self,
        kp_max: float,
        kd_max: float,
        ki_max: float,
        rise_rate: float,
        fall_rate: float,
        initial: float | None = None,
        mode: Mode = "normal",
    ) -> None:
        self.kp_max = positive("kp_max", kp_max)
        self.kd_max = positive("kd_max", kd_max, allow_zero=True)
        self.ki_max = positive("ki_max", ki_max, allow_zero=True)
        self.rise_rate = positive("rise_rate", rise_rate)
        self.fall_rate = positive("fall_rate", fall_rate)
        start = self.kp_max if initial is None else positive("initial", initial, allow_zero=True)
        if start > self.kp_max:
            raise ConfigError(f"initial must lie in [0, kp_max={self.kp_max}], got {initial!r}")
        self._mode = choice("mode", mode, MODES)
        self._time = 0.0
        self._switch_time = 0.0  # t_0
        self._switch_kp = start  # K_p(t_0)
        self._kp = start

    @property
    def mode(self) -> str:
        """The current mode, "normal" or "adaptive"."""
        return self._mode

    @property
    def time(self) -> float:
        """Time since the schedule was created [s]."""
        return self._time

    @property
    def switch_time(self) -> float:
        """t_0: when the current mode began [s]."""
        return self._switch_time

    @property
    def factor(self) -> float:
        """K_p / K_p,max in [0, 1], the scale of every gain."""
        return self._kp / self.kp_max

    @property
    def gains(self) -> Gains:
        """The current (K_p, K_d, K_i)."""
        return Gains(self._kp, self.factor * self.kd_max, self.factor * self.ki_max)

    @property
    def compliant(self) -> bool:
        """True at zero stiffness: gravity compensation only (see the module docstring)."""
        return self._kp == 0.0

    def step(self, dt: float, mode: Mode) -> Gains:
        """Advance the time by dt in the given mode and return the gains at the new time.

        A mode different from the current one switches at the start of the step: t_0 becomes the
        current time and K_p(t_0) the current stiffness.

        Args:
            dt: Time step >= 0 [s].
            mode: "normal" (eq. 5.10) or "adaptive" (eq. 5.11).

        Returns:
            (K_p, K_d, K_i) at time + dt.
        """
        step = positive("dt", dt, allow_zero=True)
        if choice("mode", mode, MODES) != self._mode:
            self._mode, self._switch_time, self._switch_kp = mode, self._time, self._kp
        self._time += step
        elapsed = self._time - self._switch_time
        if self._mode == "normal":
            self._kp = min(self._switch_kp + self.rise_rate * elapsed, self.kp_max)  # eq. 5.10
        else:
            self._kp = max(self._switch_kp - self.fall_rate * elapsed, 0.0)  # eq. 5.11
        return self.gains
