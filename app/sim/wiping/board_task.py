"""Wiping a board that moves and tilts (thesis fig. 5.4): the pattern kept in the board's frame."""

from __future__ import annotations

import mujoco
import numpy as np
import numpy.typing as npt

from app.sim.controller import site_pose
from app.sim.leader_follower.base import (
    Desired,
    LeaderFollowerTask,
    check_pose,
    leader_twist,
    quat_of,
)
from app.sim.scene import Scene, SceneError
from vmp import quaternion as quat
from vmp._validate import positive, vector
from vmp.basis import CosineExponentialBasis
from vmp.ccmp import CoordinateChangeMP, to_leader_frame, to_world
from vmp.datasets.wiping import wiping_demo
from vmp.elementary import minimum_jerk
from vmp.exceptions import ConfigError
from vmp.periodic import PeriodicVMP
from vmp.wiping import decompose


def wiping_pattern(
    rng: int | np.random.Generator | None = 0,
    amplitude: float = 0.05,
    frequency: float = 0.5,
    pattern: str = "circle",
    n_kernels: int = 20,
) -> PeriodicVMP:
    """A 2-D periodic wiping pattern learned as in sec. 5.1.1 (fig. 5.2).

    A generated human-like demonstration (:func:`vmp.datasets.wiping.wiping_demo`, 12 s on a
    horizontal plane) is split by :func:`vmp.wiping.decompose`; its periodic follower, centred
    on 0 and in [m], is returned. Its two plane coordinates are used as board coordinates.
    """
    t, y, _ = wiping_demo(
        rng,
        duration=12.0,
        frequency=frequency,
        amplitude=amplitude,
        drift=0.1,
        plane=(np.zeros(3), np.array([0.0, 0.0, 1.0])),
        pattern=pattern,
    )
    return decompose(t, y, n_kernels=n_kernels).follower


class BoardWipingTask(LeaderFollowerTask):
    """Wiping a moving, tilting board (thesis fig. 5.4) in the wiping scene.

    The follower is the position of the sponge's wiping face (its centre) in the board's frame:
    ``pattern`` (a 2-D :class:`PeriodicVMP` of board (x, y) offsets in [m] around ``center``)
    at the height of the board's top surface minus ``press``, learned as a 3-D periodic CC-MP
    from a demonstration on the board at its home pose (eq. 5.1). Each tick the board's current
    pose (``data.mocap_pos/quat`` of ``board``) maps the pattern to the world (eq. 5.2). The
    hand's orientation is fixed in the board's frame: the hand on its side, fingers (site z)
    along the board's x axis, the sponge face (the site's -y side) flat on the board.

    The hand first moves from where it is to the pattern's start, lifted ``lift`` above the
    surface and then lowered onto it (``approach_time`` seconds, stage "approach"); then the
    pattern runs (stage "wiping"; the phase is the pattern's angle, 0 when wiping begins).

    Measured (``state()``): the sponge's centre (its box geom) in the board's frame against
    where the learned pattern puts it on the surface (the face point plus the sponge's half
    thickness along the normal, without the press-in): ``relative_position_error`` the 3-D
    distance [m], ``relative_orientation_error`` the hand site's orientation error in the board
    frame [rad]; ``details``: ``in_plane_error`` [m] (the board x-y part of that distance),
    ``surface_distance`` [m] (signed sponge-board distance, ``mj_geomDistance``, negative =
    penetration), ``contact_force`` [N] (sponge-board normal force), ``tool_tilt`` [rad] (how far
    the sponge has turned in the hand from its grasp at home: the weld is soft),
    ``board_x/y/z`` [m] and ``board_tilt`` [rad] (angle of the board normal from world z).

    Args:
        scene: A loaded scene (``"wiping"``).
        pattern: 2-D periodic pattern in board coordinates [m]; default :func:`wiping_pattern`.
        center: (2,) board (x, y) in [m] the pattern is centred on (the default lies in the
            right hand's comfortable reach with the board at its home pose).
        press: Press-in depth [m] of the target below the surface (>= 0).
        arm: The wiping hand (holding the tool).
        board: Name of the board's mocap body; its first box geom is the wiping surface.
        tool: Name of the tool body (welded to the hand); its first box geom is the sponge.
        approach_time: Duration in [s] of the approach to the pattern's start.
        lift: Height in [m] above the surface from which the sponge is lowered.
        control_dt: Control period in [s].
        lead: Servo-lag preview in [s] (see :class:`LeaderFollowerTask`).
    """

    name = "wiping"

    def __init__(
        self,
        scene: Scene,
        pattern: PeriodicVMP | None = None,
        center: npt.ArrayLike = (-0.13, -0.15),
        press: float = 0.006,
        arm: str = "right",
        board: str = "wiping_board",
        tool: str = "sponge",
        approach_time: float = 2.0,
        lift: float = 0.02,
        control_dt: float = 0.01,
        lead: float = 0.07,
    ) -> None:
        super().__init__(scene, (arm,), control_dt, lead)
        self.arm = arm
        model = scene.model
        self._mocap, self._board_geom = self._board(model, board)
        self._tool_geom = self._box_of(model, tool, "tool")
        self.center = vector("pattern center", center, 2)
        self.press = positive("press", press, allow_zero=True)
        self.approach_time = positive("approach_time", approach_time)
        self.lift = positive("lift", lift, allow_zero=True)
        pattern = wiping_pattern() if pattern is None else pattern
        if not isinstance(pattern, PeriodicVMP) or pattern.n_dims != 2:
            raise ConfigError("pattern must be a fitted 2-D PeriodicVMP of board (x, y) offsets in [m]")
        scene.reset_home()
        self._home_board = self.board_pose()
        # Board frame: the top surface's height; site orientation: y = board normal, z = board x.
        self.surface = float(model.geom_pos[self._board_geom][2] + model.geom_size[self._board_geom][2])
        self.hand_in_board = quat_of(np.column_stack([[0.0, 1.0, 0.0], [0.0, 0.0, 1.0], [1.0, 0.0, 0.0]]))
        self._tool_in_site, self.tool_half = self._tool_face()
        self._grasp = self._tool_in_hand()
        self.ccmp = self._learn(pattern)
        self._pending: np.ndarray | None = None
        self.reset()

    # ---------------------------------------------------------------- public
    def set_board_pose(self, pose: npt.ArrayLike) -> None:
        """Move the board (its mocap body) to ``pose`` (7,) at the next tick."""
        pose = check_pose("board pose", pose)
        self._pending = pose

    set_leader_pose = set_board_pose

    def board_pose(self) -> np.ndarray:
        """(7,) the board's current pose (mocap_pos, mocap_quat)."""
        data = self.scene.data
        return np.concatenate([data.mocap_pos[self._mocap], quat.normalize(data.mocap_quat[self._mocap])])

    def pattern_local(self, phase: npt.ArrayLike) -> np.ndarray:
        """(n, 3) learned sponge-face positions in the board's frame [m] at pattern angles (n,) [rad]."""
        return self.ccmp.local(phase)

    def tool_pose(self) -> np.ndarray:
        """(7,) measured world pose of the sponge (its box geom's centre and axes)."""
        data = self.scene.data
        return np.concatenate([data.geom_xpos[self._tool_geom], quat_of(data.geom_xmat[self._tool_geom])])

    # ---------------------------------------------------------------- set-up
    @staticmethod
    def _board(model: mujoco.MjModel, board: str) -> tuple[int, int]:
        body = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, board)
        if body < 0 or model.body_mocapid[body] < 0:
            raise SceneError(f"the scene has no mocap body '{board}' to wipe (load the 'wiping' scene)")
        return int(model.body_mocapid[body]), BoardWipingTask._box_of(model, board, "board")

    @staticmethod
    def _box_of(model: mujoco.MjModel, body_name: str, what: str) -> int:
        body = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, body_name)
        boxes = [
            g
            for g in range(model.ngeom)
            if body >= 0 and model.geom_bodyid[g] == body and model.geom_type[g] == mujoco.mjtGeom.mjGEOM_BOX
        ]
        if not boxes:
            raise SceneError(f"the scene has no {what} body '{body_name}' with a box geom")
        return boxes[0]

    def _tool_face(self) -> tuple[np.ndarray, float]:
        """Centre of the sponge's face on the site's -y side in the site frame, and the sponge's
        half thickness [m] across that face."""
        data, geom = self.scene.data, self._tool_geom
        site = site_pose(self.scene, self.arm)
        site_rotation = quat.to_matrix(site[3:])
        centre = site_rotation.T @ (data.geom_xpos[geom] - site[:3])
        in_site = site_rotation.T @ data.geom_xmat[geom].reshape(3, 3)  # the geom's axes in the site frame
        half = float(np.abs(in_site[1]) @ self.scene.model.geom_size[geom])  # extent along site y
        return centre - np.array([0.0, half, 0.0]), half

    def _tool_in_hand(self) -> np.ndarray:
        """(4,) the sponge's orientation relative to the hand site (the grasp, at home)."""
        return to_leader_frame(site_pose(self.scene, self.arm), self.tool_pose())[3:]

    def _learn(self, pattern: PeriodicVMP) -> CoordinateChangeMP:
        """The 3-D periodic CC-MP of the face centre, from one demonstrated cycle on the home board."""
        t = np.linspace(0.0, pattern.period, 200, endpoint=False)
        offsets = pattern.mean(pattern.phase(t))
        local = np.column_stack(
            [self.center + offsets, np.full(len(t), self.surface - self.press)]
        )  # (n, 3) in the board frame
        world = to_world(self._home_board, local)  # what the sponge did in the world
        basis = pattern.basis
        assert isinstance(basis, CosineExponentialBasis)
        follower = PeriodicVMP(basis)
        ccmp = CoordinateChangeMP(follower)
        demo = (t, np.tile(self._home_board, (len(t), 1)), world)
        follower.fit(ccmp.local_demos([demo]), period=pattern.period)  # eq. 5.1
        self.pattern = follower
        return ccmp

    # ---------------------------------------------------------------- hooks
    def _restart(self) -> None:
        self._time = 0.0
        self._start_local = to_leader_frame(self.board_pose(), site_pose(self.scene, self.arm))

    def _inputs(self) -> None:
        if self._pending is not None:
            data = self.scene.data
            data.mocap_pos[self._mocap], data.mocap_quat[self._mocap] = self._pending[:3], self._pending[3:]
            self._pending = None

    def _leader(self) -> np.ndarray:
        return self.board_pose()

    def _site_local(self, face: np.ndarray) -> np.ndarray:
        """(7,) the hand site's pose in the board frame that puts the sponge face at ``face`` (3,)."""
        position = face - quat.to_matrix(self.hand_in_board) @ self._tool_in_site
        return np.concatenate([position, self.hand_in_board])

    def _desired(self, ahead: float) -> Desired:
        board = self._leader()
        wiping_time = self._time + ahead - self.approach_time
        phase = float(self.ccmp.phase([max(wiping_time, 0.0)])[0])
        follower = self.pattern
        face = self.ccmp.local([phase])[0]
        if wiping_time >= 0.0:
            rate = 2.0 * np.pi / follower.period
            twist = np.concatenate([follower.mean([phase], order=1)[0] * rate, np.zeros(3)])
            site_local, stage = self._site_local(face), "wiping"
        else:
            site_local, twist, stage = self._approach(face, self._time + ahead), np.zeros(6), "approach"
            face = site_local[:3] + quat.to_matrix(site_local[3:]) @ self._tool_in_site
        return Desired(
            targets={self.arm: to_world(board, site_local)},
            twists={self.arm: leader_twist(board, twist)},
            local=face,
            phase=phase,
            stage=stage,
        )

    def _approach(self, face: np.ndarray, t: float) -> np.ndarray:
        """(7,) site pose in the board frame at time t of the approach to the sponge face ``face``."""
        goal = self._site_local(face)
        lifted = goal[:3] + np.array([0.0, 0.0, self.lift + self.press])
        split = 0.75 * self.approach_time
        s = float(minimum_jerk(t / split))
        if t < split:
            position = self._start_local[:3] + s * (lifted - self._start_local[:3])
        else:
            position = lifted + float(minimum_jerk((t - split) / (self.approach_time - split))) * (
                goal[:3] - lifted
            )
        return np.concatenate([position, quat.normalize(quat.slerp(self._start_local[3:], goal[3:], s))])

    def _measure(self, desired: Desired) -> tuple[float, float, dict[str, float]]:
        board = self._leader()
        model, data = self.scene.model, self.scene.data
        tool = self.tool_pose()
        centre = to_leader_frame(board, tool[:3])  # the sponge's centre in the board frame
        # where the learned pattern puts the sponge's centre, on the surface (without the press-in)
        learned = desired.local + np.array([0.0, 0.0, self.tool_half + self.press])
        site_local = to_leader_frame(board, site_pose(self.scene, self.arm))
        goal_q = to_leader_frame(board, desired.targets[self.arm])[3:]
        force = 0.0
        pair = {self._tool_geom, self._board_geom}
        for i in range(data.ncon):
            if {int(data.contact[i].geom1), int(data.contact[i].geom2)} == pair:
                wrench = np.empty(6)
                mujoco.mj_contactForce(model, data, i, wrench)
                force += float(wrench[0])
        gap = mujoco.mj_geomDistance(model, data, self._tool_geom, self._board_geom, 0.5, None)
        in_hand = quat.multiply(quat.conjugate(site_pose(self.scene, self.arm)[3:]), tool[3:])
        normal = quat.to_matrix(board[3:])[:, 2]
        details = {
            "in_plane_error": float(np.linalg.norm(centre[:2] - learned[:2])),
            "surface_distance": float(gap),
            "contact_force": force,
            "tool_tilt": float(quat.geodesic_distance(in_hand, self._grasp)),
            "board_x": float(board[0]),
            "board_y": float(board[1]),
            "board_z": float(board[2]),
            "board_tilt": float(np.arccos(np.clip(normal[2], -1.0, 1.0))),
        }
        position_error = float(np.linalg.norm(centre - learned))
        return position_error, float(quat.geodesic_distance(site_local[3:], goal_q)), details
