"""Leader-follower tasks in MuJoCo on the Coordinate Change MP (thesis sec. 5.1, eq. 5.1-5.2).

Each task learns its follower in the leader's frame with :class:`vmp.ccmp.CoordinateChangeMP`
and, at every control tick, maps the learned local motion back to the world with the leader's
*current* pose (eq. 5.2); the :class:`~app.sim.controller.TaskSpaceController` (mink
differential IK, one QP for all controlled hands) turns that into joint targets.

* :class:`DockingTask` (fig. 5.1): the hand approaches a target frame the user drags, along a
  task-space VMP learned in the target's frame (a straight final approach along the target's
  z axis); moving the target mid-approach re-targets the whole remaining approach.
* :class:`WipingTask` (fig. 5.4): a periodic wiping pattern expressed in the frame of the
  mocap board ``wiping_board``; the sponge's face is held on the board surface (a constant
  press-in along the board normal, no force control) and the pattern moves and tilts with it.
* :class:`BimanualTask` (fig. 5.9): the left hand plays a task-space VMP (via-points only on
  the leader), the right hand follows in the left hand's frame the relative pose of the two
  grasps at home, both arms in one IK QP.

Threads: :meth:`~LeaderFollowerTask.step` runs one control tick (MuJoCo steps for
``control_dt``, 10 ms by default) and is meant to be called by one simulation loop; every
public method takes the task's lock, so ``set_leader_pose`` and friends may be called from any
other thread (a UI dragging a gizmo) and take effect at the next tick. :meth:`state` returns
the snapshot published by the last tick without touching MuJoCo. A non-finite or exploding
state resets the scene to home with a :class:`RuntimeWarning` (as the skill runner does).

Poses are [x, y, z in m, qw, qx, qy, qz] in the world unless said otherwise.
"""

from app.sim.leader_follower.base import LeaderFollowerState, LeaderFollowerTask, PoseSmoother, check_pose
from app.sim.leader_follower.bimanual import BimanualTask, carry_skill
from app.sim.leader_follower.board_wiping import WipingTask, wiping_pattern
from app.sim.leader_follower.docking import (
    DOCKING_TARGET_POSITION,
    DockingTask,
    default_docking_target,
    docking_demo,
)

__all__ = [
    "DOCKING_TARGET_POSITION",
    "BimanualTask",
    "DockingTask",
    "LeaderFollowerState",
    "LeaderFollowerTask",
    "PoseSmoother",
    "WipingTask",
    "carry_skill",
    "check_pose",
    "default_docking_target",
    "docking_demo",
    "wiping_pattern",
]
