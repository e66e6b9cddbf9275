"""Leader-follower tasks in MuJoCo on the Coordinate Change MP (thesis sec. 5.1, eq. 5.1-5.2).

Each task learns its follower in the leader's frame with :class:`vmp.ccmp.CoordinateChangeMP`
and, at every control tick, maps the learned local motion back to the world with the leader's
*current* pose (eq. 5.2); the :class:`~app.sim.controller.TaskSpaceController` (mink
differential IK, one QP for all controlled hands) turns that into joint targets.

* :class:`DockingTask` (fig. 5.1): the hand approaches a target frame the user drags, along a
  task-space VMP learned in the target's frame (a straight final approach along the target's
  z axis); moving the target mid-approach re-targets the whole remaining approach.
* :class:`~app.sim.wiping.board_task.BoardWipingTask` (fig. 5.4), with the rest of the wiping
  code in :mod:`app.sim.wiping`: a periodic wiping pattern in the frame of a moving board.
* :class:`BimanualTask` (fig. 5.9): the left hand plays a task-space VMP (via-points only on
  the leader), the right hand follows in the left hand's frame the relative pose of the two
  grasps at home, both arms in one IK QP.

Each task is a :class:`~app.sim.loop.Controller`: a :class:`~app.sim.loop.SimulationLoop`
calls :meth:`~LeaderFollowerTask.tick` (MuJoCo for ``control_dt``, 10 ms by default), owns the
thread and the health check, and runs ``set_leader_pose`` and friends from other threads as
queued closures between ticks; :meth:`~LeaderFollowerTask.status` feeds its snapshots.

Poses are [x, y, z in m, qw, qx, qy, qz] in the world unless said otherwise.
"""

from app.sim.leader_follower.base import LeaderFollowerState, LeaderFollowerTask, PoseSmoother, check_pose
from app.sim.leader_follower.bimanual import BimanualTask, carry_skill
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
    "carry_skill",
    "check_pose",
    "default_docking_target",
    "docking_demo",
]
