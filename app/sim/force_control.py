"""Adaptive force control of the wiping hand (thesis sec. 5.2.1-5.2.2, fig. 5.11-5.14) in MuJoCo.

The right hand holds the sponge on the wiping board (:mod:`app.sim.wiping_task`) and wipes a
periodic VMP stroke learned in the board's frame. Every control step (10 ms, 100 Hz) of
:meth:`CompliantWiping.step`:

1. **Measure.** Board pose (mocap), hand position and velocity in the board frame (finite
   difference of the hand site's board coordinates), and the force of the board on the sponge,
   summed over their contacts, in the board frame (z: normal force, x, y: friction), averaged
   over the step's physics substeps (a 100 Hz sensor over a 500 Hz simulation). This is the
   tool-surface force a wrist F/T sensor would give after removing the hand's weight and
   inertia, without the sensor's offset. White noise (:class:`SensorNoise`, seeded; 0.1 N,
   2 mm/s) is added to force and velocity; the controller and the predictive models see only
   the noisy values.
2. **Predict and adapt** (fig. 5.11 left). The last L velocities and forces go to the force
   predictive model (or the mixture of models): its log-probability of the force window is the
   score; :class:`vmp.control.AbnormalScore` integrates it and chooses the mode;
   :class:`vmp.control.StiffnessSchedule` ramps the stiffness up (normal mode, eq. 5.10, 0 to
   full in 0.5 s) or down (adaptive mode, eq. 5.11, full to 0 in 0.2 s). The schedule's K_p,
   K_d, K_i are the force PID's; their factor s = K_p / K_p,max scales every other gain alike:
   the joint impedance and the alignment PID.
3. **Force PID** along the inward normal (the tool axis): v_f = K_p e + K_i int e + K_d de/dt,
   e = F_d - F_n (K_p = 0.008 m/(N s), K_i = 0.005 m/(N s^2), K_d = 0), bounded to 2 cm/s and
   integrated into the commanded depth of the sponge's face below the surface (bounded to
   2 cm). Conditional integration: the integral runs only in contact (F_n > F_d / 2) and
   unsaturated, so it does not wind up while the tool is in the air.
4. **Alignment PID** (fig. 5.12): the rotation taking the tool axis onto the board's inward
   normal gives v_r = s (K_p a + K_i int a + K_d da/dt) (5 1/s, 5 1/s^2, 0), integrated into a
   correction (at most 0.3 rad) of the commanded orientation. It corrects the residual tilt in
   contact; it is off while re-engaging (below), where it would wind up on the large errors
   left by a push.
5. **Impedance command.** The desired pose is the stroke mapped to the world with the board's
   current pose (CC-MP, eq. 5.2), ``offset`` below the surface, with the nominal tool
   orientation (tool axis against the board normal) times the correction; the feed-forward
   twist is the stroke's velocity, v_f along the normal, v_r, and the board's own motion. It is
   tracked by *joint-space impedance* through the arm's MuJoCo position actuators: mink's
   differential IK (:class:`app.sim.controller.TaskSpaceController`, from the measured joints)
   turns the pose error into joint targets q_d, and the actuators apply
   tau = s K_q (q_d + (K_d,q / K_q) qdot_d - q) - s K_d,q qdot = s K_q (q_d - q) + s K_d,q (qdot_d - qdot),
   a PD on the position and the velocity error (qdot_d: the feed-forward twist through the
   damped Jacobian pseudo-inverse), with K_q, K_d,q the scene's actuator gains (400 / 300 /
   100 N m/rad, critical damping) scaled by s at every step (``actuator_gainprm[:, 0]``,
   ``actuator_biasprm[:, 1:3]``). The pose error is saturated (3 cm, 0.3 rad) before the IK, so
   the spring force stays bounded when the hand is far from its target (after a push). Every
   force reaches the arm through the actuators, within their force ranges: nothing is teleported.

Why joint space rather than J^T Cartesian impedance: the humanoid's actuators are position
servos; scaling their kp / kd *is* the arm's stiffness, zero stiffness is exactly zero actuator
force, and the actuators' force ranges keep limiting the torques. The price is a posture-
dependent Cartesian stiffness (about 1 kN/m at the sponge: 6.4 N of friction drag the sponge
about 8 mm behind the stroke). Damping the velocity error, not the velocity, removes the servo
lag (tracking 23 mm RMS without it, 8.6 mm with it, 1.4 mm without contact).

Zero stiffness = gravity compensation only: every arm body has ``gravcomp="1"``; the sponge is
added to the gravity model as a payload (``body_gravcomp`` of the welded sponge set to 1, which
for a welded body is what the joint torques J^T m g of a payload-aware controller do). Without
it the limp arm sinks 4.6 cm in 1 s under the sponge's 23 g; with it the joints drift below
1e-10 rad in 1 s. While compliant the PIDs' integrals and the alignment correction are reset.

Force coupling (optional, thesis eq. 5.6-5.9): with a :class:`vmp.control.ForceCoupling` c
over the stroke's board (x, y) s, the commanded depth in contact is c(s) + u, u the force PID's
integrated depth; c(s)'s rate along the stroke is fed forward like v_f, and after each step c
learns the executed c(s) + u at s. On a surface that departs from the plane the pattern assumes
the PID alone lags a periodic force error; c learns the shape and u tends to zero (measured in
``tests/app/sim/test_force_coupling_sim.py``: 4-degree tilt, 1.14 N RMS per period with the PID
alone, 0.3 N with the coupling from the second period on).

Re-engagement (our addition; the thesis does not say how contact resumes). After a compliant
phase the force loop waits until the stiffness is full again, the hand is back over the stroke
(in-plane error < 1.5 cm) and the tool aligned (tilt < 3 degrees), hovering 1 cm above the
surface; then the force PID presses again from there. Without it the sponge lands tilted and
behind the stroke, and the abnormal contact transient re-triggers the adaptive mode.

The push (:class:`Push`) is a scripted ``data.xfrc_applied`` on the forearm: a person's hand
grabbing it and moving it along a path, a spring-damper capped at a person's force.

The controller owns the scene; it changes the model: the arm's actuator gains at every step,
the sponge's ``body_gravcomp`` and the grasp weld's ``solref`` (0.004 s instead of 0.02 s: the
default lets the 23 g sponge sink 9 mm into the hand under 9 N, so the fingers touch the
board; the weld stands for a rigid grasp).

Measured (seed 0, board at 45 degrees, F_d = 8 N, normal mode, 2-6 s): normal force 8.00 N
mean, 0.65-0.7 N RMS error (5.5-10 N over the stroke; friction coefficient 0.8), in-plane
tracking error 8.6 mm RMS, tool tilt 0.74 degrees RMS; about 1 ms of CPU per control step
without a predictive model, 2 ms with one or two.
"""

from __future__ import annotations

import math
from collections import deque
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import mujoco
import numpy as np
import numpy.typing as npt

from app.sim.controller import TaskSpaceController, site_pose
from app.sim.scene import Scene
from app.sim.wiping_task import (
    BOARD_POSE,
    TOOL_IN_BOARD,
    WipingPattern,
    WipingTask,
    pose_rotation,
)
from vmp import quaternion as quat
from vmp.control import AbnormalScore, ForceCoupling, Mode, StiffnessSchedule
from vmp.control.predictive import ForcePredictiveModel, PredictiveMixture, sliding_windows
from vmp.elementary import minimum_jerk
from vmp.exceptions import ConfigError

Predictor = ForcePredictiveModel | PredictiveMixture
#: The logged signal names the predictive models learn from: input and output.
INPUT, OUTPUT = "velocity", "force"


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


@dataclass(frozen=True)
class SensorNoise:
    """White noise on the measured force and velocity (what a real F/T sensor and encoders give).

    Attributes:
        force: Standard deviation per axis of the force [N].
        velocity: Standard deviation per axis of the hand velocity [m/s].
    """

    force: float = 0.1
    velocity: float = 0.002


@dataclass(frozen=True)
class Push:
    """A scripted external force on an arm body through ``data.xfrc_applied`` (a person's push).

    The person's hand grabs the body's centre of mass at ``start`` and moves from there by
    ``displacement`` along a minimum-jerk path over the first ``ramp`` of ``duration``, then
    holds; it pulls the body like a spring-damper (``stiffness``, ``damping``), at most
    ``max_force``, and lets go at ``start + duration``. With ``constant`` given, the force is that
    constant vector over the window instead.

    Attributes:
        start: Time the push begins [s] (controller time).
        duration: Length of the push [s].
        displacement: (3,) world displacement [m] of the person's hand over the push.
        stiffness: Spring of the grip [N/m].
        damping: Damping of the grip [N s/m].
        max_force: Largest force magnitude [N].
        ramp: Fraction of ``duration`` the hand takes to reach the displacement.
        body: Body pushed.
        constant: (3,) constant world force [N] instead of the grip, or None.
    """

    start: float
    duration: float
    displacement: tuple[float, float, float] = (0.0, 0.0, 0.0)
    stiffness: float = 400.0
    damping: float = 30.0
    max_force: float = 60.0
    ramp: float = 0.4
    body: str = "right_forearm"
    constant: tuple[float, float, float] | None = None

    @property
    def end(self) -> float:
        """Time the push ends [s]."""
        return self.start + self.duration

    def active(self, t: float) -> bool:
        """Whether the push acts at time t [s]."""
        return self.start <= t < self.end


@dataclass
class StepRecord:
    """What one control step measured and commanded; ``time`` is the step's start.

    Attributes:
        time: Controller time [s] since the wiping started.
        mode: "normal" or "adaptive" (the schedule's mode at this step).
        stiffness: Stiffness factor K_p / K_p,max in [0, 1].
        kp: The schedule's K_p at this step (the force PID's) [m/(N s)].
        score: Log-probability of the last force window (nan before L steps or without a model).
        abnormal_score: The detector's A after this step (nan without a detector).
        normal_force: Measured normal force [N] (pressing > 0).
        target_force: F_d [N].
        force: (3,) measured force of the board on the sponge, board frame [N].
        velocity: (3,) measured hand velocity, board frame [m/s].
        hand: (3,) hand-site position, board frame [m].
        desired: (2,) the stroke's board (x, y) [m].
        tracking_error: In-plane distance [m] between hand and stroke, board coordinates.
        offset: Commanded depth of the sponge face below the surface [m].
        tilt: Angle [rad] between the tool axis and the board's inward normal.
        push: (3,) external force on the arm, world frame [N].
        coupling: The force coupling's part c(s) [m] of ``offset`` (0 without a coupling).
    """

    time: float
    mode: str
    stiffness: float
    kp: float
    score: float
    abnormal_score: float
    normal_force: float
    target_force: float
    force: np.ndarray
    velocity: np.ndarray
    hand: np.ndarray
    desired: np.ndarray
    tracking_error: float
    offset: float
    tilt: float
    push: np.ndarray
    coupling: float = 0.0


@dataclass
class WipingLog:
    """The records of a run; :meth:`array` stacks one field over the steps."""

    records: list[StepRecord] = field(default_factory=list)

    def __len__(self) -> int:
        return len(self.records)

    def array(self, name: str) -> np.ndarray:
        """Field ``name`` over the steps: (n,) for scalars, (n, 3) for vectors; "mode" gives strings."""
        if name == "mode":
            return np.array([r.mode for r in self.records])
        return np.array([getattr(r, name) for r in self.records], dtype=float)

    def between(self, start: float, end: float) -> WipingLog:
        """The records with start <= time < end [s]."""
        return WipingLog([r for r in self.records if start <= r.time < end])

    def windows(self, length: int) -> tuple[np.ndarray, np.ndarray]:
        """(m, L, 3) velocity and (m, L, 3) force sliding windows, the predictive models' data."""
        return sliding_windows(self.array(INPUT), length), sliding_windows(self.array(OUTPUT), length)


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


def fit_force_model(
    log: WipingLog,
    window: int = 16,
    seed: int = 0,
    *,
    hidden: int = 16,
    n_components: int = 2,
    n_steps: int = 300,
    batch_size: int | None = 128,
) -> ForcePredictiveModel:
    """A force predictive model (Bi-GRU MDN, eq. 5.12) trained on a run's velocity -> force windows.

    Args:
        log: The run (normal wiping, or a failed recovery).
        window: L [samples].
        seed: Seed of the network's initial weights and batches.
        hidden, n_components, n_steps, batch_size: As in
            :class:`~vmp.control.predictive.ForcePredictiveModel`.
    """
    model = ForcePredictiveModel(
        window,
        3,
        3,
        hidden=hidden,
        n_components=n_components,
        n_steps=n_steps,
        batch_size=batch_size,
        seed=seed,
    )
    return model.fit(*log.windows(window))


def detector_from_normal(
    scores: npt.ArrayLike, dt: float, horizon: float = 1.0, tolerance: float = 0.5, percentile: float = 1.0
) -> AbnormalScore:
    """An abnormal-score detector calibrated on the scores of normal wiping (held-out windows).

    Rule (ours; the thesis gives no numbers): each score is clipped from below at the
    ``percentile``-th percentile of the normal scores (the floor), so every window below it
    counts as equally abnormal, (mean - floor) dt per step. The threshold lies below the lowest
    normal A over the horizon by ``tolerance`` (mean - floor): abnormal windows adding up to less
    than about ``tolerance`` seconds within a horizon do not alarm, more do (the thesis: the
    integral "avoids the reaction to short disturbances or noisy force sensor measurement").

    Args:
        scores: (n,) scores of normal wiping at the control step ``dt``; n dt >= horizon.
        dt: Control step [s].
        horizon: Integration horizon T [s].
        tolerance: Tolerated abnormal time per horizon [s], in (0, horizon).
        percentile: Percentile of the normal scores taken as the floor, in (0, 50).
    """
    values = np.asarray(scores, dtype=float)
    if not 0.0 < tolerance < horizon:
        raise ConfigError(f"tolerance must lie in (0, horizon={horizon}), got {tolerance!r}")
    if not 0.0 < percentile < 50.0:
        raise ConfigError(f"percentile must lie in (0, 50), got {percentile!r}")
    floor = float(np.percentile(values, percentile))
    normal = AbnormalScore.from_normal(values, dt, horizon, 0.0, floor)
    return AbnormalScore(normal.threshold - tolerance * (float(values.mean()) - floor), horizon, floor)


def predicted_normal_force(model: ForcePredictiveModel, log: WipingLog) -> tuple[np.ndarray, np.ndarray]:
    """(n,) mean and (n,) std [N] of the normal force the model predicts at each step of ``log``.

    For step i >= L - 1 the prediction is the last sample of the window ending at i (the
    model's K components moment-matched); the first L - 1 steps are nan.
    """
    velocities, _ = log.windows(model.window)
    mixture = model.predict(velocities)
    m, k = mixture.means.shape[:2]
    means = mixture.means.reshape(m, k, model.window, 3)[:, :, -1, 2]
    variances = mixture.variances.reshape(m, k, model.window, 3)[:, :, -1, 2]
    weights = mixture.weights
    mean = np.sum(weights * means, axis=1)
    variance = np.sum(weights * (variances + means**2), axis=1) - mean**2
    pad = np.full(model.window - 1, np.nan)
    return np.concatenate([pad, mean]), np.concatenate([pad, np.sqrt(np.clip(variance, 0.0, None))])


class CompliantWiping:
    """The adaptive force controller of fig. 5.11 wiping with the right hand (see the module docstring).

    Args:
        scene: A freshly loaded ``wiping`` scene; the controller changes its model (gains, payload).
        pattern: The stroke in board coordinates.
        gains: Gains at full stiffness, ramps and bounds.
        target_force: F_d [N].
        board_pose: (7,) board pose set at the start, or None to keep the scene's.
        board_motion: Optional t -> (7,) board pose [s -> pose], applied every step (mocap).
        predictor: Force predictive model or mixture; None runs without adaptation.
        detector: Abnormal score integrating the predictor's scores; it chooses the mode.
        mode: Force the mode ("normal" or "adaptive") instead of the detector's; None: the
            detector's, "normal" without one. Can be changed between steps (``forced_mode``).
        initial_stiffness: Stiffness factor at t = 0 in [0, 1].
        pushes: Scripted pushes on the arm.
        arm: The arm holding the sponge.
        control_dt: Control period [s] (whole physics steps; 0.01 = 100 Hz).
        approach: Seconds spent moving stiffly to 1 cm above the stroke's start before t = 0
            (not logged); 0 starts where the hand is.
        velocity_feedforward: Damp the velocity error rather than the velocity (see step 5).
        noise: Sensor noise; None for the default :class:`SensorNoise`.
        seed: Seed of the sensor noise.
        log_limit: Keep at least the last ``log_limit`` records in :attr:`log` and at most twice
            as many (for a studio that runs for hours); None keeps every record.
        coupling: Optional force coupling c(s) (thesis eq. 5.6-5.9) over the stroke's board
            (x, y) s: while the force loop presses, the commanded depth is c(s) + u, u the force
            PID's integrated depth (:attr:`offset`), and after each step the coupling learns
            the executed c(s) + u at s (``coupling.update(s, u)``). The PID is unchanged; over
            the periods c takes over the surface's shape the PID had to correct. None (the
            default): no coupling, the depth is u.

    Attributes:
        log: Every step's :class:`StepRecord` (see ``log_limit``).
        schedule: The stiffness schedule; ``schedule.factor`` is the current stiffness.
        engaged: Whether the force loop presses (False while compliant and re-engaging).
        forced_mode: The mode forced on the schedule, or None for the detector's.

    Example:
        >>> wiping = CompliantWiping(Scene.load("wiping"), WipingPattern.learn(0))
        >>> record = wiping.step()  # one 10 ms control step
        >>> log = wiping.run(5.0)  # or many
    """

    def __init__(
        self,
        scene: Scene,
        pattern: WipingPattern,
        *,
        gains: ForceControlGains | None = None,
        target_force: float = 8.0,
        board_pose: npt.ArrayLike | None = BOARD_POSE,
        board_motion: Callable[[float], np.ndarray] | None = None,
        predictor: Predictor | None = None,
        detector: AbnormalScore | None = None,
        mode: Mode | None = None,
        initial_stiffness: float = 1.0,
        pushes: Sequence[Push] = (),
        arm: str = "right",
        control_dt: float = 0.01,
        approach: float = 1.5,
        velocity_feedforward: bool = True,
        noise: SensorNoise | None = None,
        seed: int = 0,
        log_limit: int | None = None,
        coupling: ForceCoupling | None = None,
    ) -> None:
        if not 0.0 <= initial_stiffness <= 1.0:
            raise ConfigError(f"initial_stiffness must lie in [0, 1], got {initial_stiffness!r}")
        if log_limit is not None and log_limit < 1:
            raise ConfigError(f"log_limit must be None or >= 1, got {log_limit!r}")
        self.scene, self.pattern, self.arm = scene, pattern, arm
        self.gains = gains or ForceControlGains()
        self.target_force = float(target_force)
        self.predictor, self.detector, self.forced_mode = predictor, detector, mode
        self.pushes = tuple(pushes)
        self.board_motion = board_motion
        self.velocity_feedforward = velocity_feedforward
        self.log_limit = log_limit
        self.coupling = coupling
        self.noise = SensorNoise() if noise is None else noise
        self._rng = np.random.default_rng(seed)
        model = scene.model
        self.substeps = max(1, round(control_dt / model.opt.timestep))
        self.dt = self.substeps * model.opt.timestep
        self.task = WipingTask(scene, arm)
        if board_pose is not None:
            self.task.set_board_pose(board_pose)
        model.body_gravcomp[self.task.tool_body] = 1.0  # the sponge is a payload of the gravity model
        model.eq_solref[self.task.grasp] = (0.004, 1.0)  # a rigid grasp (see the module docstring)
        mujoco.mj_forward(model, scene.data)
        indices = scene.arm(arm)
        self.actuators, self._dofs = indices.actuators, indices.qvel
        self.kp_joint, self.kd_joint = joint_gains(model, self.actuators)
        g = self.gains
        self.schedule = StiffnessSchedule(
            g.force_kp,
            g.force_kd,
            g.force_ki,
            rise_rate=g.force_kp / g.rise_time,
            fall_rate=g.force_kp / g.fall_time,
            initial=initial_stiffness * g.force_kp,
        )
        self.controller = TaskSpaceController(scene, (arm,), ik_dt=self.dt)
        self._push_bodies = [mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, p.body) for p in self.pushes]
        self._grabs: dict[int, np.ndarray] = {}
        self.window = self._window(predictor)
        self._velocities: deque[np.ndarray] = deque(maxlen=self.window)
        self._forces: deque[np.ndarray] = deque(maxlen=self.window)
        self.time, self._steps = 0.0, 0
        self.offset = 0.0
        self._previous_coupling: float | None = None
        self.engaged = True
        self.correction = np.zeros(3)
        self._force_integral, self._force_error = 0.0, math.nan
        self._tilt_integral, self._tilt_error = np.zeros(3), np.full(3, np.nan)
        self._force = np.zeros(3)
        self._previous_hand: np.ndarray | None = None
        self._previous_board: np.ndarray | None = None
        self.log = WipingLog()
        self._apply_gains(self.schedule.factor)
        if approach > 0:
            self._approach(approach)

    @staticmethod
    def _window(predictor: Predictor | None) -> int:
        if isinstance(predictor, PredictiveMixture):
            if not predictor.models:
                raise ConfigError("the predictive mixture holds no model")
            return predictor.models[0].window
        return predictor.window if predictor is not None else 16

    def attach_predictor(self, predictor: Predictor, detector: AbnormalScore) -> None:
        """Start adapting with ``predictor`` and ``detector`` from the next step on.

        Raises:
            ConfigError: The predictor's window differs from the one the controller collects.
        """
        window = self._window(predictor)
        if window != self.window:
            raise ConfigError(
                f"the predictor's window is {window} steps, the controller collects {self.window}"
            )
        self.predictor, self.detector = predictor, detector

    # ------------------------------------------------------------ helpers
    def _board(self) -> np.ndarray:
        if self.board_motion is not None:
            self.task.set_board_pose(self.board_motion(self.time))
        return self.task.board_pose()

    def _apply_gains(self, factor: float) -> None:
        set_joint_gains(self.scene.model, self.actuators, factor * self.kp_joint, factor * self.kd_joint)

    def _approach(self, seconds: float) -> None:
        """Move stiffly to 1 cm above the stroke's start with the tool aligned (not logged)."""
        board = self._board()
        goal = self.task.site_target(self.pattern.local(0.0)[0], -0.01, board)
        orientation = quat.multiply(board[3:], TOOL_IN_BOARD)
        for _ in range(round(seconds / self.dt)):
            self._command(goal, orientation, np.zeros(6))
            mujoco.mj_step(self.scene.model, self.scene.data, self.substeps)

    def _command(self, position: np.ndarray, orientation: np.ndarray, twist: np.ndarray) -> None:
        """Impedance command: saturated pose error -> IK -> joint targets (+ velocity lead)."""
        g, model, data = self.gains, self.scene.model, self.scene.data
        pose = site_pose(self.scene, self.arm)
        error = position - pose[:3]
        distance = float(np.linalg.norm(error))
        if distance > g.max_position_error:
            error *= g.max_position_error / distance
        rotation = quat.log(quat.multiply(orientation, quat.conjugate(pose[3:])))
        angle = float(np.linalg.norm(rotation))
        if angle > g.max_angle_error:
            rotation *= g.max_angle_error / angle
        target = (pose[:3] + error, quat.multiply(quat.exp(rotation), pose[3:]))
        self.controller.command({self.arm: target}, {self.arm: twist})
        if self.velocity_feedforward:
            jacobian = np.zeros((6, model.nv))
            mujoco.mj_jacSite(model, data, jacobian[:3], jacobian[3:], self.task.site)
            j = jacobian[:, self._dofs]
            qdot = j.T @ np.linalg.solve(j @ j.T + 1e-4 * np.eye(6), twist)
            low, high = model.actuator_ctrlrange[self.actuators].T
            lead = self.kd_joint / self.kp_joint * qdot  # kp (q_d + lead - q) - kd qdot
            data.ctrl[self.actuators] = np.clip(data.ctrl[self.actuators] + lead, low, high)

    def _apply_pushes(self) -> np.ndarray:
        """Write the active pushes into ``xfrc_applied``; returns their (3,) total force [N]."""
        model, data = self.scene.model, self.scene.data
        data.xfrc_applied[:] = 0.0
        total = np.zeros(3)
        for i, (push, body) in enumerate(zip(self.pushes, self._push_bodies, strict=True)):
            if not push.active(self.time):
                self._grabs.pop(i, None)
                continue
            if push.constant is not None:
                force = np.asarray(push.constant, dtype=float)
            else:
                grab = self._grabs.setdefault(i, data.xipos[body].copy())
                s = min((self.time - push.start) / (push.ramp * push.duration), 1.0)
                hand = grab + np.asarray(push.displacement) * minimum_jerk(s)
                velocity = np.zeros(6)
                mujoco.mj_objectVelocity(model, data, mujoco.mjtObj.mjOBJ_BODY, body, velocity, 0)
                force = push.stiffness * (hand - data.xipos[body]) - push.damping * velocity[3:]
                magnitude = float(np.linalg.norm(force))
                if magnitude > push.max_force:
                    force *= push.max_force / magnitude
            data.xfrc_applied[body, :3] += force
            total += force
        return total

    def _mode(self, score: float) -> tuple[Mode, float]:
        abnormal = math.nan
        mode: Mode = "normal"
        if self.detector is not None and not math.isnan(score):
            abnormal = self.detector.update(score, self.dt)
            mode = self.detector.mode
        return (self.forced_mode or mode), abnormal

    # ------------------------------------------------------------ control
    def step(self) -> StepRecord:
        """One control step (``dt``, 10 ms by default): measure, adapt, command, simulate."""
        model, data, g, dt = self.scene.model, self.scene.data, self.gains, self.dt
        board = self._board()
        rotation = pose_rotation(board)
        hand = self.task.hand_local(board)
        velocity = np.zeros(3) if self._previous_hand is None else (hand - self._previous_hand) / dt
        self._previous_hand = hand
        force = self._force + self.noise.force * self._rng.standard_normal(3)
        velocity = velocity + self.noise.velocity * self._rng.standard_normal(3)
        self._velocities.append(velocity)
        self._forces.append(force)

        # force predictive model -> score -> abnormal score -> mode -> stiffness (fig. 5.11)
        score = math.nan
        if self.predictor is not None and len(self._forces) == self.window:
            score = max(self.predictor.score(np.array(self._velocities), np.array(self._forces)), -1e300)
        mode, abnormal = self._mode(score)
        kp, kd, ki = self.schedule.step(dt, mode)
        factor = self.schedule.factor
        self._apply_gains(factor)
        xy, xy_velocity = self.pattern.local(self.time)
        tracking_error = float(np.linalg.norm(hand[:2] - xy))
        tool_axis = data.site_xmat[self.task.site].reshape(3, 3)[:, 2]
        cross = np.cross(tool_axis, -rotation[:, 2])
        sine, cosine = float(np.linalg.norm(cross)), float(np.dot(tool_axis, -rotation[:, 2]))
        tilt = math.atan2(sine, cosine)
        if self.schedule.compliant:  # gravity compensation only: reset the PIDs' states
            self._force_integral, self._force_error = 0.0, math.nan
            self._tilt_integral, self._tilt_error = np.zeros(3), np.full(3, np.nan)
            self.correction = np.zeros(3)
            self.engaged = False
        elif not self.engaged and (
            factor >= 1.0 and tracking_error < g.engage_distance and tilt < g.engage_tilt
        ):
            self.engaged = True  # back over the stroke and aligned: press again

        # force PID along the inward normal -> v_f, integrated into the commanded depth
        v_f = 0.0
        if self.engaged:
            error = self.target_force - force[2]
            derivative = 0.0 if math.isnan(self._force_error) else (error - self._force_error) / dt
            self._force_error = error
            v_f = kp * error + ki * self._force_integral + kd * derivative
            v_f = float(np.clip(v_f, -g.max_force_velocity, g.max_force_velocity))
            depth = self.offset + v_f * dt
            if abs(depth) < g.max_offset and force[2] > 0.5 * self.target_force:
                self._force_integral += error * dt  # conditional integration: in contact, unsaturated
            self.offset = float(np.clip(depth, -g.max_offset, g.max_offset))
        else:  # re-engagement after a compliant phase: hover over the stroke
            self.offset = -g.hover

        # alignment PID: tool axis onto the board's inward normal -> v_r, integrated correction;
        # it corrects the residual tilt in contact; while re-engaging the nominal orientation
        # alone brings the tool back (no wind-up over the large errors after a push)
        v_r = np.zeros(3)
        if self.engaged:
            tilt_error = cross * (tilt / sine) if sine > 1e-12 else np.zeros(3)
            tilt_rate = np.zeros(3) if np.isnan(self._tilt_error[0]) else (tilt_error - self._tilt_error) / dt
            self._tilt_error = tilt_error
            self._tilt_integral += tilt_error * dt
            v_r = factor * (
                g.align_kp * tilt_error + g.align_ki * self._tilt_integral + g.align_kd * tilt_rate
            )
            correction = self.correction + v_r * dt
            angle = float(np.linalg.norm(correction))
            self.correction = (
                correction * (g.max_correction / angle) if angle > g.max_correction else correction
            )

        # force coupling (eq. 5.7): c(s) at the stroke's board (x, y) on top of the PID's depth u;
        # its rate along the stroke (finite difference) is fed forward like v_f
        coupled, v_c = 0.0, 0.0
        if self.coupling is not None and self.engaged:
            coupled = float(self.coupling(xy)[0])
            if self._previous_coupling is not None:
                v_c = (coupled - self._previous_coupling) / dt
            self._previous_coupling = coupled
        else:
            self._previous_coupling = None
        depth = self.offset + coupled

        # the stroke in the board's current frame (CC-MP) + the force offset -> impedance command
        position = self.task.site_target(xy, depth, board)
        orientation = quat.multiply(quat.exp(self.correction), quat.multiply(board[3:], TOOL_IN_BOARD))
        twist = np.zeros(6)
        twist[:3] = rotation @ np.array([xy_velocity[0], xy_velocity[1], 0.0]) - (v_f + v_c) * rotation[:, 2]
        twist[3:] = v_r
        if self._previous_board is not None and not np.array_equal(board, self._previous_board):
            # the board's own motion, by finite differences of its pose
            before = self.task.site_target(xy, depth, self._previous_board)
            twist[:3] += (position - before) / dt
            turn = quat.multiply(board[3:], quat.conjugate(self._previous_board[3:]))
            twist[3:] += quat.log(turn) / dt
        self._previous_board = board
        self._command(position, orientation, twist)

        # the push and the physics; the force is averaged over the substeps
        push = self._apply_pushes()
        total = np.zeros(3)
        for _ in range(self.substeps):
            mujoco.mj_step(model, data)
            total += self.task.contact_force(board)
        self._force = total / self.substeps
        if self.coupling is not None and self.engaged:
            self.coupling.update(xy, self.offset)  # learns the executed c(s) + u at s

        record = StepRecord(
            time=self.time,
            mode=self.schedule.mode,
            stiffness=factor,
            kp=kp,
            score=score,
            abnormal_score=abnormal,
            normal_force=float(force[2]),
            target_force=self.target_force,
            force=force,
            velocity=velocity,
            hand=hand,
            desired=xy,
            tracking_error=tracking_error,
            offset=depth,
            tilt=tilt,
            push=push,
            coupling=coupled,
        )
        self._steps += 1
        self.time = round(self._steps * dt, 9)  # no drift from repeated sums
        self.log.records.append(record)
        if self.log_limit is not None and len(self.log.records) >= 2 * self.log_limit:
            del self.log.records[: -self.log_limit]
        return record

    def run(self, seconds: float, on_step: Callable[[StepRecord], None] | None = None) -> WipingLog:
        """Run ``seconds`` of control steps (calling ``on_step`` after each); returns their log."""
        records = []
        for _ in range(round(seconds / self.dt)):
            record = self.step()
            records.append(record)
            if on_step is not None:
                on_step(record)
        return WipingLog(records)


#: The studio's name for the same controller.
WipingController = CompliantWiping
