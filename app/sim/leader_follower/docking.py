"""Docking onto a target the user drags (thesis fig. 5.1), on the Coordinate Change MP."""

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
    quat_of,
)
from app.sim.scene import Scene
from vmp import quaternion as quat
from vmp._validate import positive
from vmp.ccmp import CCDemonstration, CoordinateChangeMP, to_leader_frame, to_world
from vmp.elementary import minimum_jerk
from vmp.taskspace import TaskSpaceVMP

#: Position [m] of the default docking target in front of the right shoulder, at table height
#: (its y is mirrored for the left arm).
DOCKING_TARGET_POSITION = (0.50, -0.30, 0.85)


def default_docking_target(scene: Scene, arm: str = "right") -> np.ndarray:
    """(7,) a docking target in front of ``arm``'s shoulder at table height.

    Position :data:`DOCKING_TARGET_POSITION` (y mirrored for a hand on the left), orientation
    the hand's home orientation pitched 20 degrees down (fingers, the site z axis, forward-down).
    """
    data = mujoco.MjData(scene.model)
    mujoco.mj_resetDataKeyframe(scene.model, data, scene.home_key)
    mujoco.mj_forward(scene.model, data)
    site = scene.arm(arm).site
    home = np.concatenate([data.site_xpos[site], quat_of(data.site_xmat[site])])
    x, y, z = DOCKING_TARGET_POSITION
    position = np.array([x, abs(y) if home[1] > 0 else -abs(y), z])
    return np.concatenate([position, quat.multiply(quat.exp([0.0, np.deg2rad(20.0), 0.0]), home[3:])])


def docking_demo(
    hand: npt.ArrayLike,
    target: npt.ArrayLike,
    duration: float = 3.0,
    approach_distance: float = 0.10,
    rate: float = 100.0,
) -> CCDemonstration:
    """A docking demonstration (fig. 5.1) as a CC-MP triple (t, leader poses, follower poses).

    The hand moves (minimum jerk, 65 % of the time) from ``hand`` to a pre-docking pose
    ``approach_distance`` behind the target along the target's z axis, turning to the target's
    orientation on the way, then straight in along that axis to the target (35 %). The target
    stands still.

    Args:
        hand: (7,) start pose of the hand.
        target: (7,) target pose (the leader).
        duration: Duration in [s].
        approach_distance: Length of the straight final approach in [m], >= 0.
        rate: Samples per second.
    """
    hand, target = check_pose("hand pose", hand), check_pose("target pose", target)
    duration, rate = positive("duration", duration), positive("rate", rate)
    distance = positive("approach_distance", approach_distance, allow_zero=True)
    t = np.linspace(0.0, duration, max(round(duration * rate) + 1, 10))
    split = 0.65 * duration
    pre_dock = target[:3] - distance * quat.to_matrix(target[3:])[:, 2]
    first, second = minimum_jerk(t / split), minimum_jerk((t - split) / (duration - split))
    position = np.where(
        (t <= split)[:, None],
        hand[:3] + first[:, None] * (pre_dock - hand[:3]),
        pre_dock + second[:, None] * (target[:3] - pre_dock),
    )
    orientation = quat.normalize(quat.slerp(hand[3:], target[3:], first))
    follower = np.hstack([position, orientation])
    return t, np.tile(target, (len(t), 1)), follower


class DockingTask(LeaderFollowerTask):
    """Docking onto a target frame the user moves (thesis fig. 5.1), in the reach scene.

    The follower, a :class:`TaskSpaceVMP` of the hand site's pose in the target's frame, is
    learned from ``demos`` (CC-MP triples in the world) or, by default, from
    :func:`docking_demo` between the hand's home pose and the initial target. Each (re)start
    sets the VMP's start to the hand's current pose in the target's frame, so the approach
    begins where the hand is; its goal is the target's own frame (the hand site coincides with
    the target). The target the follower is mapped with is the user's target smoothed by a
    :class:`PoseSmoother` (a dragged target re-targets the approach smoothly instead of making
    the hand jump); once the phase reaches 0 the hand keeps tracking the target.

    ``state().details``: ``target_position_error`` [m] and ``target_orientation_error`` [rad]
    between the hand and the user's (unsmoothed) target.

    Args:
        scene: A loaded scene (``"reach"``).
        arm: The docking hand.
        target: (7,) initial target pose; default :func:`default_docking_target`.
        demos: CC-MP demonstrations (t, target poses (n, 7), hand poses (n, 7)) in the world.
        duration: Approach duration in [s] (the VMP's duration).
        approach_distance: Straight final approach of the default demonstration in [m].
        n_kernels: Kernels per dimension of the follower VMP.
        smoothing: Time constant in [s] of the target smoothing (0: none).
        control_dt: Control period in [s].
        lead: Servo-lag preview in [s] (see :class:`LeaderFollowerTask`).
    """

    name = "docking"

    def __init__(
        self,
        scene: Scene,
        arm: str = "right",
        target: npt.ArrayLike | None = None,
        demos: Sequence[CCDemonstration] | None = None,
        duration: float = 3.0,
        approach_distance: float = 0.10,
        n_kernels: int = 20,
        smoothing: float = 0.15,
        control_dt: float = 0.01,
        lead: float = 0.07,
    ) -> None:
        super().__init__(scene, (arm,), control_dt, lead)
        self.arm = arm
        scene.reset_home()
        self._target = (
            default_docking_target(scene, arm) if target is None else check_pose("target pose", target)
        )
        if demos is None:
            demos = [docking_demo(site_pose(scene, arm), self._target, duration, approach_distance)]
        self.skill = TaskSpaceVMP(n_kernels)
        self.ccmp = CoordinateChangeMP(self.skill).fit(demos)
        self.skill.duration = positive("duration", duration)
        self.smoother = PoseSmoother(smoothing)
        self.reset()

    def set_leader_pose(self, pose: npt.ArrayLike) -> None:
        """Move the target to ``pose`` (7,); the approach re-targets from the next tick on."""
        pose = check_pose("target pose", pose)
        self._target = pose

    set_target_pose = set_leader_pose

    def target_pose(self) -> np.ndarray:
        """(7,) the user's current target pose."""
        return self._target.copy()

    def _restart(self) -> None:
        self._time = 0.0
        self.smoother.reset(self._target)
        local_hand = to_leader_frame(self._target, site_pose(self.scene, self.arm))
        self.skill.set_start_pose(local_hand)

    def _inputs(self) -> None:
        self.smoother.update(self._target, self.control_dt)

    def _leader(self) -> np.ndarray:
        return self.smoother.pose

    def _desired(self, ahead: float) -> Desired:
        x = float(self.ccmp.phase([self._time + ahead])[0])
        local = self.skill.mean([x])[0]
        leader = self._leader()
        twist = np.zeros(6) if x <= 0.0 else leader_twist(leader, self.skill.velocity([x])[0])
        return Desired(
            targets={self.arm: to_world(leader, local)},
            twists={self.arm: twist},
            local=local,
            phase=x,
            stage="approaching" if x > 0.0 else "docked",
        )

    def _measure(self, desired: Desired) -> tuple[float, float, dict[str, float]]:
        hand = site_pose(self.scene, self.arm)
        position_error, angle_error = pose_error(to_leader_frame(self._leader(), hand), desired.local)
        target_position, target_angle = pose_error(hand, self._target)
        details = {"target_position_error": target_position, "target_orientation_error": target_angle}
        return position_error, angle_error, details
