"""Stiffness of the wiping arm: the controller's gains at full stiffness and the joint
impedance through the arm's MuJoCo position actuators (their kp / kd scaled by the stiffness
factor s = K_p / K_p,max at every control step; s = 0 leaves gravity compensation only).
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np
import numpy.typing as npt

from vmp.exceptions import ConfigError


@dataclass(frozen=True)
class ForceControlGains:
    """Maxima of the PID gains (the normal mode's), ramps and bounds of the controller.

    The force PID's K_d and the alignment PID's K_d default to 0: measured, K_d = 2e-4 m/N on
    the noisy contact force already destabilises the contact (the PI loop is stable and the
    derivative adds nothing at this bandwidth). They are kept so the PID of the thesis is complete.

    Attributes:
        force_kp: Force PID K_p: velocity along the inward normal per newton of error [m/(N s)].
        force_ki: Force PID K_i [m/(N s^2)].
        force_kd: Force PID K_d [m/N].
        align_kp: Alignment PID K_p: angular velocity per radian of tool tilt [1/s].
        align_ki: Alignment PID K_i [1/s^2].
        align_kd: Alignment PID K_d [-].
        rise_time: Time [s] from zero to full stiffness in normal mode (beta_p = K_p,max / rise_time).
        fall_time: Time [s] from full to zero stiffness in adaptive mode (alpha_p = K_p,max / fall_time).
        max_offset: Bound [m] of the commanded depth below the surface (either sign).
        max_force_velocity: Bound [m/s] of the force PID's v_f (the approach speed).
        max_correction: Bound [rad] of the alignment PID's orientation correction.
        max_position_error: Saturation [m] of the position error the impedance acts on.
        max_angle_error: Saturation [rad] of the orientation error the impedance acts on.
        hover: Height [m] of the sponge above the surface while re-engaging after compliance.
        engage_distance: In-plane tracking error [m] below which the force loop re-engages.
        engage_tilt: Tool tilt [rad] below which the force loop re-engages.
        min_damping: Fraction of the actuators' joint damping kept however low the stiffness
            (the damping scales with max(s, min_damping)); 0 leaves a compliant arm only the
            joints' passive damping, 7 % of the actuators' at the shoulder.
    """

    force_kp: float = 0.008
    force_ki: float = 0.005
    force_kd: float = 0.0
    align_kp: float = 5.0
    align_ki: float = 5.0
    align_kd: float = 0.0
    rise_time: float = 0.5
    fall_time: float = 0.2
    max_offset: float = 0.02
    max_force_velocity: float = 0.02
    max_correction: float = 0.3
    max_position_error: float = 0.03
    max_angle_error: float = 0.3
    hover: float = 0.01
    engage_distance: float = 0.015
    engage_tilt: float = 0.05
    min_damping: float = 0.0

    def __post_init__(self) -> None:
        if not 0.0 <= self.min_damping <= 1.0:
            raise ConfigError(f"min_damping must lie in [0, 1], got {self.min_damping!r}")


def joint_gains(model: mujoco.MjModel, actuators: npt.ArrayLike) -> tuple[np.ndarray, np.ndarray]:
    """(kp, kd) of position actuators (gainprm[0] = kp, biasprm = [0, -kp, -kd])."""
    ids = np.asarray(actuators, dtype=int)
    return model.actuator_gainprm[ids, 0].copy(), -model.actuator_biasprm[ids, 2].copy()


def set_joint_gains(
    model: mujoco.MjModel, actuators: npt.ArrayLike, kp: npt.ArrayLike, kd: npt.ArrayLike
) -> None:
    """Set position-actuator gains: force = kp (ctrl - q) - kd qdot; kp = kd = 0 gives no force."""
    ids = np.asarray(actuators, dtype=int)
    stiffness, damping = np.asarray(kp, dtype=float), np.asarray(kd, dtype=float)
    model.actuator_gainprm[ids, 0] = stiffness
    model.actuator_biasprm[ids, 1] = -stiffness
    model.actuator_biasprm[ids, 2] = -damping
