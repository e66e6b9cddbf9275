"""Bimanual carrying (thesis fig. 5.9): the right hand follows the left in the left hand's frame."""

from __future__ import annotations

from collections.abc import Sequence

import mujoco
import numpy as np
import numpy.typing as npt

from app.sim.controller import site_pose
from app.sim.leader_follower.base import (
    Desired,
    LeaderFollowerTask,
    PoseSmoother,
    check_pose,
    leader_twist,
    pose_error,
)
from app.sim.scene import Scene
from vmp._validate import positive, vector
from vmp.ccmp import CCDemonstration, CoordinateChangeMP, to_leader_frame, to_world
from vmp.elementary import minimum_jerk
from vmp.exceptions import ConfigError, ViaPointError
from vmp.phase import LinearPhase
from vmp.taskspace import PoseViaPoint, TaskSpaceVMP


def carry_skill(
    start: npt.ArrayLike,
    shift: npt.ArrayLike = (0.05, 0.0, -0.08),
    duration: float = 3.0,
    n_kernels: int = 10,
) -> TaskSpaceVMP:
    """A task-space VMP that carries a hand from ``start`` (7,) by ``shift`` [m] (minimum jerk,
    orientation kept) in ``duration`` seconds: by default it lowers the board 8 cm and moves it
    5 cm forward (placing it down, fig. 5.9)."""
    start = check_pose("start pose", start)
    shift = vector("shift", shift, 3)
    t = np.linspace(0.0, positive("duration", duration), 100)
    position = start[:3] + minimum_jerk(t / duration)[:, None] * shift
    poses = np.hstack([position, np.tile(start[3:], (len(t), 1))])
    return TaskSpaceVMP(n_kernels).fit([(t, poses)])


class BimanualTask(LeaderFollowerTask):
    """Carrying a board with both hands (thesis fig. 5.9) in the bimanual scene.

    The leader hand plays ``leader_skill``, a task-space VMP in the world (default
    :func:`carry_skill` from its home pose); via-points go on the leader only
    (:meth:`add_via_point`). The follower hand is a CC-MP in the leader hand's frame, learned
    from ``follower_demos`` or, by default, from the relative pose of the two grasps at home (a
    static relative pose: the board stays rigid). Both hands are solved in one IK QP, the
    follower's target mapped with the leader's *desired* pose, so the relative pose does not
    suffer the leader's servo lag twice.

    The user may also drag the leader: :meth:`set_leader_pose` suspends the skill (phase
    frozen, stage "manual") and the leader follows the dragged pose through a
    :class:`PoseSmoother`; :meth:`release_leader` brings it back onto the skill's pose at the
    frozen phase (stage "returning") and then continues playing. The skill plays once after
    each (re)start (stages "playing", then "finished" holding its goal).

    ``state().details``: ``board_x/y/z`` [m] of the carried board's centre,
    ``leader_position_error`` [m] and ``leader_orientation_error`` [rad] of the leader hand
    from its desired pose.

    Args:
        scene: A loaded scene (``"bimanual"``).
        leader_skill: The leader's task-space VMP; default :func:`carry_skill`.
        follower_demos: CC-MP demonstrations (t, leader poses, follower poses) in the world.
        leader_arm / follower_arm: The two hands.
        smoothing: Time constant in [s] of the dragged-leader smoothing.
        control_dt: Control period in [s].
        lead: Servo-lag preview in [s] (see :class:`LeaderFollowerTask`).
    """

    name = "bimanual"

    def __init__(
        self,
        scene: Scene,
        leader_skill: TaskSpaceVMP | None = None,
        follower_demos: Sequence[CCDemonstration] | None = None,
        leader_arm: str = "left",
        follower_arm: str = "right",
        smoothing: float = 0.1,
        control_dt: float = 0.01,
        lead: float = 0.07,
    ) -> None:
        if leader_arm == follower_arm:
            raise ConfigError(f"leader and follower must be different arms, got {leader_arm!r} twice")
        super().__init__(scene, (leader_arm, follower_arm), control_dt, lead)
        self.leader_arm, self.follower_arm = leader_arm, follower_arm
        scene.reset_home()
        leader_home, follower_home = site_pose(scene, leader_arm), site_pose(scene, follower_arm)
        self.skill = carry_skill(leader_home) if leader_skill is None else self._check_skill(leader_skill)
        if follower_demos is None:
            t = np.linspace(0.0, self.skill.duration, 20)
            follower_demos = [(t, np.tile(leader_home, (20, 1)), np.tile(follower_home, (20, 1)))]
        self.follower = TaskSpaceVMP(5)
        self.ccmp = CoordinateChangeMP(self.follower).fit(follower_demos)
        self.follower.duration = self.skill.duration
        self.smoother = PoseSmoother(smoothing)
        self._x, self._mode = 1.0, "returning"
        self._manual: np.ndarray | None = None
        self.reset()

    # ---------------------------------------------------------------- public
    def set_leader_pose(self, pose: npt.ArrayLike) -> None:
        """Drag the leader hand towards ``pose`` (7,): the skill's phase freezes until released."""
        pose = check_pose("leader pose", pose)
        if self._mode != "manual":
            self.smoother.reset(self._leader())
        self._manual, self._mode = pose, "manual"

    def release_leader(self) -> None:
        """End dragging: return onto the skill's pose at the frozen phase, then continue playing."""
        if self._mode == "manual":
            self._manual, self._mode = None, "returning"

    def add_via_point(self, point: PoseViaPoint) -> None:
        """Add a via-point to the leader's skill (the follower keeps its relative pose).

        Before the motion starts (phase 1) it is inserted as is; while playing, the position
        part re-plans the rest of the motion from the leader's desired position and velocity
        (no jump, sec. 3.3.4) and must lie ahead of the current phase.

        Raises:
            ViaPointError: Not a PoseViaPoint, behind the current phase, or cannot be met.
        """
        if not isinstance(point, PoseViaPoint):
            raise ViaPointError(f"point must be a PoseViaPoint, got {type(point).__name__}")
        if self._x >= 1.0:
            self.skill.add_via_point(point)
            return
        if point.x >= self._x:
            raise ViaPointError(
                f"a via-point must lie ahead of the current phase {self._x:.3f}, got {point.x}"
            )
        here = self.skill.mean([self._x])[0, :3]
        velocity = self.skill.velocity([self._x])[0, :3] if self._mode == "playing" else np.zeros(3)
        self.skill.replan(self._x, here, velocity, [point])

    def set_leader_skill(self, skill: TaskSpaceVMP) -> None:
        """Play ``skill`` from its start (the leader first moves onto its start pose)."""
        skill = self._check_skill(skill)
        self.skill = skill
        self.follower.duration = skill.duration
        self._restart()

    @property
    def relative_pose(self) -> np.ndarray:
        """(7,) the follower's learned pose in the leader's frame at the current phase."""
        return np.asarray(self.follower.mean([self._x])[0])

    # ---------------------------------------------------------------- hooks
    @staticmethod
    def _check_skill(skill: TaskSpaceVMP) -> TaskSpaceVMP:
        if not isinstance(skill, TaskSpaceVMP):
            raise ConfigError(f"leader_skill must be a TaskSpaceVMP, got {type(skill).__name__}")
        return skill

    def _restart(self) -> None:
        self._time, self._x, self._mode, self._manual = 0.0, 1.0, "returning", None
        self.smoother.reset(site_pose(self.scene, self.leader_arm))

    def _skill_pose(self) -> np.ndarray:
        return np.asarray(self.skill.mean([self._x])[0])

    def _inputs(self) -> None:
        if self._mode == "manual" and self._manual is not None:
            self.smoother.update(self._manual, self.control_dt)
        elif self._mode == "returning":
            goal = self._skill_pose()
            self.smoother.update(goal, self.control_dt)
            if self.smoother.settled(goal):
                self._mode = "playing"

    def _leader(self) -> np.ndarray:
        return self._skill_pose() if self._mode in ("playing", "finished") else self.smoother.pose

    def _advance(self) -> None:
        self._time += self.control_dt
        if self._mode == "playing":
            self._x = float(LinearPhase(self.skill.duration).step(self._x, self.control_dt))
            if self._x <= 0.0:
                self._mode = "finished"

    def _desired(self, ahead: float) -> Desired:
        x = self._x
        if self._mode == "playing":
            x = max(x - ahead / self.skill.duration, 0.0)
        leader = (
            np.asarray(self.skill.mean([x])[0]) if self._mode in ("playing", "finished") else self._leader()
        )
        local = np.asarray(self.follower.mean([x])[0])
        follower = to_world(leader, local)
        if self._mode == "playing" and x > 0.0:
            lead_twist = self.skill.velocity([x])[0]
            local_twist = leader_twist(leader, self.follower.velocity([x])[0])
            lever = follower[:3] - leader[:3]
            follow_twist = np.concatenate(
                [
                    lead_twist[:3] + np.cross(lead_twist[3:], lever) + local_twist[:3],
                    lead_twist[3:] + local_twist[3:],
                ]
            )
        else:
            lead_twist = follow_twist = np.zeros(6)
        return Desired(
            targets={self.leader_arm: leader, self.follower_arm: follower},
            twists={self.leader_arm: lead_twist, self.follower_arm: follow_twist},
            local=local,
            phase=x,
            stage=self._mode,
        )

    def _measure(self, desired: Desired) -> tuple[float, float, dict[str, float]]:
        leader = site_pose(self.scene, self.leader_arm)
        follower = to_leader_frame(leader, site_pose(self.scene, self.follower_arm))
        position_error, angle_error = pose_error(follower, desired.local)
        leader_position, leader_angle = pose_error(leader, desired.targets[self.leader_arm])
        details = {"leader_position_error": leader_position, "leader_orientation_error": leader_angle}
        board = mujoco.mj_name2id(self.scene.model, mujoco.mjtObj.mjOBJ_BODY, "carried_board")
        if board >= 0:
            x, y, z = (float(v) for v in self.scene.data.xpos[board])
            details.update(board_x=x, board_y=y, board_z=z)
        return position_error, angle_error, details
