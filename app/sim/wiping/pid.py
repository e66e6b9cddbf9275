"""The two PID loops of the wiping controller (thesis fig. 5.11-5.12).

:class:`NormalForcePID` presses the tool along the board's inward normal: its velocity
v_f = K_p e + K_i int e + K_d de/dt on the force error e = F_d - F_n is integrated into the
commanded depth of the sponge's face below the surface (:attr:`NormalForcePID.depth`), with
conditional integration (only in contact and unsaturated). :class:`AlignmentPID` turns the tool
axis onto the inward normal: v_r = s (K_p a + K_i int a + K_d da/dt) on the tilt vector a,
integrated into a bounded orientation correction (:attr:`AlignmentPID.correction`). Both reset
their states while the arm is compliant.
"""

from __future__ import annotations

import math

import numpy as np

from app.sim.wiping.gains import ForceControlGains


class NormalForcePID:
    """Force PID along the normal -> v_f [m/s], integrated into the commanded depth [m].

    Args:
        gains: Bounds (``max_force_velocity``, ``max_offset``) and the hover height.
    """

    def __init__(self, gains: ForceControlGains) -> None:
        self.gains = gains
        self.depth = 0.0
        self.integral, self._error = 0.0, math.nan

    def reset(self) -> None:
        """Forget the integral and the last error (while compliant)."""
        self.integral, self._error = 0.0, math.nan

    def hover(self) -> None:
        """Hold the face ``gains.hover`` above the surface (re-engaging after compliance)."""
        self.depth = -self.gains.hover

    def step(self, force: float, target: float, kp: float, ki: float, kd: float, dt: float) -> float:
        """One step on the measured normal force ``force`` [N] against ``target`` [N].

        Args:
            force: Measured normal force F_n [N] (pressing > 0).
            target: F_d [N].
            kp, ki, kd: The schedule's gains at this step.
            dt: Control step [s].

        Returns:
            v_f [m/s], bounded by ``gains.max_force_velocity``; :attr:`depth` moved by v_f dt.
        """
        g = self.gains
        error = target - force
        derivative = 0.0 if math.isnan(self._error) else (error - self._error) / dt
        self._error = error
        v_f = kp * error + ki * self.integral + kd * derivative
        v_f = float(np.clip(v_f, -g.max_force_velocity, g.max_force_velocity))
        depth = self.depth + v_f * dt
        if abs(depth) < g.max_offset and force > 0.5 * target:
            self.integral += error * dt  # conditional integration: in contact, unsaturated
        self.depth = float(np.clip(depth, -g.max_offset, g.max_offset))
        return v_f


class AlignmentPID:
    """Alignment PID of the tool axis onto the board's inward normal -> v_r [rad/s] and a
    bounded orientation correction (a rotation vector [rad]).

    Args:
        gains: ``align_kp``, ``align_ki``, ``align_kd`` at full stiffness and ``max_correction``.
    """

    def __init__(self, gains: ForceControlGains) -> None:
        self.gains = gains
        self.correction = np.zeros(3)
        self.integral, self._error = np.zeros(3), np.full(3, np.nan)

    def reset(self) -> None:
        """Forget the integral, the last error and the correction (while compliant)."""
        self.integral, self._error = np.zeros(3), np.full(3, np.nan)
        self.correction = np.zeros(3)

    def step(self, tilt_error: np.ndarray, factor: float, dt: float) -> np.ndarray:
        """One step on the (3,) tilt vector (rotation axis times angle [rad], world frame).

        Args:
            tilt_error: (3,) rotation taking the tool axis onto the inward normal.
            factor: Stiffness factor s in [0, 1] scaling the gains.
            dt: Control step [s].

        Returns:
            (3,) v_r [rad/s]; :attr:`correction` moved by v_r dt, at most ``max_correction``.
        """
        g = self.gains
        rate = np.zeros(3) if np.isnan(self._error[0]) else (tilt_error - self._error) / dt
        self._error = tilt_error
        self.integral += tilt_error * dt
        v_r = factor * (g.align_kp * tilt_error + g.align_ki * self.integral + g.align_kd * rate)
        correction = self.correction + v_r * dt
        angle = float(np.linalg.norm(correction))
        self.correction = correction * (g.max_correction / angle) if angle > g.max_correction else correction
        return v_r
