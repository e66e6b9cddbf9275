"""Adaptive force control of the wiping hand (thesis sec. 5.2.1-5.2.2, fig. 5.11-5.14) in MuJoCo.

The right hand holds the sponge on the wiping board (:mod:`app.sim.wiping.board`) and wipes a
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
With ``gains.min_damping`` > 0 the joints keep that fraction of the actuators' damping however
low the stiffness (the studio's live task: half), a viscous arm that yields without being thrown.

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

import mujoco
import numpy as np
import numpy.typing as npt

from app.sim.controller import TaskSpaceController, site_pose
from app.sim.grip import grip_force
from app.sim.scene import Scene
from app.sim.wiping.board import BOARD_POSE, TOOL_IN_BOARD, WipingBoard, pose_rotation
from app.sim.wiping.force_model import Predictor
from app.sim.wiping.gains import ForceControlGains, joint_gains, set_joint_gains
from app.sim.wiping.pattern import WipingPattern
from app.sim.wiping.pid import AlignmentPID, NormalForcePID
from app.sim.wiping.push import Push
from app.sim.wiping.records import SensorNoise, StepRecord, WipingLog
from vmp import quaternion as quat
from vmp.control import AbnormalScore, ForceCoupling, Mode, StiffnessSchedule
from vmp.control.predictive import PredictiveMixture
from vmp.elementary import minimum_jerk
from vmp.exceptions import ConfigError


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
        self.board = WipingBoard(scene, arm)
        if board_pose is not None:
            self.board.set_board_pose(board_pose)
        model.body_gravcomp[self.board.tool_body] = 1.0  # the sponge is a payload of the gravity model
        model.eq_solref[self.board.grasp] = (0.004, 1.0)  # a rigid grasp (see the module docstring)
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
        self.force_pid, self.alignment = NormalForcePID(self.gains), AlignmentPID(self.gains)
        self._previous_coupling: float | None = None
        self.engaged = True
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
    def _board_pose(self) -> np.ndarray:
        if self.board_motion is not None:
            self.board.set_board_pose(self.board_motion(self.time))
        return self.board.board_pose()

    def _apply_gains(self, factor: float) -> None:
        damping = max(factor, self.gains.min_damping)
        set_joint_gains(self.scene.model, self.actuators, factor * self.kp_joint, damping * self.kd_joint)

    def _approach(self, seconds: float) -> None:
        """Move stiffly to 1 cm above the stroke's start with the tool aligned (not logged)."""
        for _ in range(round(seconds / self.dt)):
            self.approach_step()

    def approach_step(self) -> None:
        """One control step (``dt``) of the stiff approach to 1 cm above the stroke's start,
        the tool aligned; the wiping's time does not advance and nothing is logged."""
        board = self._board_pose()
        goal = self.board.site_target(self.pattern.local(0.0)[0], -0.01, board)
        orientation = quat.multiply(board[3:], TOOL_IN_BOARD)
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
            mujoco.mj_jacSite(model, data, jacobian[:3], jacobian[3:], self.board.site)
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
                force = grip_force(model, data, body, hand, push.stiffness, push.damping, push.max_force)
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
    @property
    def offset(self) -> float:
        """Commanded depth u [m] of the sponge's face below the surface (the force PID's)."""
        return self.force_pid.depth

    @property
    def correction(self) -> np.ndarray:
        """(3,) orientation correction [rad] of the alignment PID (a rotation vector)."""
        return self.alignment.correction

    def step(self) -> StepRecord:
        """One control step (``dt``, 10 ms by default): measure, adapt, command, simulate."""
        dt = self.dt
        board = self._board_pose()
        rotation = pose_rotation(board)
        hand, velocity, force = self._measure(board)

        # force predictive model -> score -> abnormal score -> mode -> stiffness (fig. 5.11)
        score = self._score()
        mode, abnormal = self._mode(score)
        kp, kd, ki = self.schedule.step(dt, mode)
        factor = self.schedule.factor
        self._apply_gains(factor)

        xy, xy_velocity = self.pattern.local(self.time)
        tracking_error = float(np.linalg.norm(hand[:2] - xy))
        tilt_error, tilt = self._tilt(rotation)
        self._engage(factor, tracking_error, tilt)
        v_f, v_r = 0.0, np.zeros(3)
        if self.engaged:  # press along the inward normal and align the tool axis with it
            v_f = self.force_pid.step(float(force[2]), self.target_force, kp, ki, kd, dt)
            v_r = self.alignment.step(tilt_error, factor, dt)
        else:  # re-engagement after a compliant phase: hover over the stroke
            self.force_pid.hover()
        coupled, v_c = self._coupling_depth(xy)
        depth = self.offset + coupled
        self._impedance(board, rotation, xy, xy_velocity, depth, v_f + v_c, v_r)
        push = self._simulate(board)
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

    # ------------------------------------------------------------ the steps of step()
    def _measure(self, board: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(3,) hand position [m], noisy (3,) velocity [m/s] and force [N], board frame; the
        velocity and force windows of the predictive model take the new samples."""
        hand = self.board.hand_local(board)
        velocity = np.zeros(3) if self._previous_hand is None else (hand - self._previous_hand) / self.dt
        self._previous_hand = hand
        force = self._force + self.noise.force * self._rng.standard_normal(3)
        velocity = velocity + self.noise.velocity * self._rng.standard_normal(3)
        self._velocities.append(velocity)
        self._forces.append(force)
        return hand, velocity, force

    def windows(self) -> tuple[np.ndarray, np.ndarray] | None:
        """The last (L, 3) velocity [m/s] and (L, 3) force [N] windows the predictor scored
        (board frame, noisy), or None before L steps."""
        if len(self._forces) < self.window:
            return None
        return np.array(self._velocities), np.array(self._forces)

    def _score(self) -> float:
        """The predictor's log-probability of the last force window (nan before L steps)."""
        if self.predictor is None or len(self._forces) < self.window:
            return math.nan
        return max(self.predictor.score(np.array(self._velocities), np.array(self._forces)), -1e300)

    def _tilt(self, rotation: np.ndarray) -> tuple[np.ndarray, float]:
        """(3,) tilt vector (axis times angle) taking the tool axis onto the board's inward
        normal, and the tilt angle [rad]."""
        tool_axis = self.scene.data.site_xmat[self.board.site].reshape(3, 3)[:, 2]
        cross = np.cross(tool_axis, -rotation[:, 2])
        sine, cosine = float(np.linalg.norm(cross)), float(np.dot(tool_axis, -rotation[:, 2]))
        tilt = math.atan2(sine, cosine)
        return (cross * (tilt / sine) if sine > 1e-12 else np.zeros(3)), tilt

    def _engage(self, factor: float, tracking_error: float, tilt: float) -> None:
        """Compliant: gravity compensation only, the PIDs reset; back at full stiffness over the
        stroke and aligned: press again."""
        g = self.gains
        if self.schedule.compliant:
            self.force_pid.reset()
            self.alignment.reset()
            self.engaged = False
        elif not self.engaged and (
            factor >= 1.0 and tracking_error < g.engage_distance and tilt < g.engage_tilt
        ):
            self.engaged = True

    def _coupling_depth(self, xy: np.ndarray) -> tuple[float, float]:
        """Force coupling (eq. 5.7): c(s) [m] at the stroke's board (x, y) and its rate [m/s]
        along the stroke (finite difference), fed forward like v_f."""
        if self.coupling is None or not self.engaged:
            self._previous_coupling = None
            return 0.0, 0.0
        coupled = float(self.coupling(xy)[0])
        rate = 0.0 if self._previous_coupling is None else (coupled - self._previous_coupling) / self.dt
        self._previous_coupling = coupled
        return coupled, rate

    def _impedance(
        self,
        board: np.ndarray,
        rotation: np.ndarray,
        xy: np.ndarray,
        xy_velocity: np.ndarray,
        depth: float,
        normal_velocity: float,
        v_r: np.ndarray,
    ) -> None:
        """The stroke in the board's current frame (CC-MP) at ``depth`` -> the impedance command,
        with the stroke's, the PIDs' (``normal_velocity`` inwards, ``v_r``) and the board's own
        velocities fed forward."""
        dt = self.dt
        position = self.board.site_target(xy, depth, board)
        orientation = quat.multiply(quat.exp(self.correction), quat.multiply(board[3:], TOOL_IN_BOARD))
        twist = np.zeros(6)
        twist[:3] = (
            rotation @ np.array([xy_velocity[0], xy_velocity[1], 0.0]) - normal_velocity * rotation[:, 2]
        )
        twist[3:] = v_r
        if self._previous_board is not None and not np.array_equal(board, self._previous_board):
            # the board's own motion, by finite differences of its pose
            before = self.board.site_target(xy, depth, self._previous_board)
            twist[:3] += (position - before) / dt
            turn = quat.multiply(board[3:], quat.conjugate(self._previous_board[3:]))
            twist[3:] += quat.log(turn) / dt
        self._previous_board = board
        self._command(position, orientation, twist)

    def _simulate(self, board: np.ndarray) -> np.ndarray:
        """The pushes and the physics for ``dt``; the contact force is averaged over the
        substeps (a 100 Hz sensor). Returns the (3,) push force [N]."""
        push = self._apply_pushes()
        total = np.zeros(3)
        for _ in range(self.substeps):
            mujoco.mj_step(self.scene.model, self.scene.data)
            total += self.board.contact_force(board)
        self._force = total / self.substeps
        return push

    def run(self, seconds: float, on_step: Callable[[StepRecord], None] | None = None) -> WipingLog:
        """Run ``seconds`` of control steps (calling ``on_step`` after each); returns their log."""
        records = []
        for _ in range(round(seconds / self.dt)):
            record = self.step()
            records.append(record)
            if on_step is not None:
                on_step(record)
        return WipingLog(records)
