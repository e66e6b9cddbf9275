"""Seeded task generators and success checks for the generalization experiments (thesis ch. 4).

* :mod:`vmp.datasets.obstacles` - three random discs, random start and goal (sec. 4.4.2).
* :mod:`vmp.datasets.docking` - between two U-shaped docking stations (sec. 4.4.3).
* :mod:`vmp.datasets.wiping` - human-like 3-D wiping motions on a tilted plane (sec. 5.1.1).
* :mod:`vmp.datasets.leader_follower` - two moving things whose leader is known (sec. 6.2.3):
  bimanual carrying, wiping a moving board, and a rigidly attached pair.

Each gives a world (geometry, query layout, the task's success test on trajectories), a
demonstrator ``make_demos(world, n, rng)`` whose demonstrations show several modes and models,
and a batched ``SuccessCheck`` for the weights of a line-elementary VMP.
"""

from vmp.datasets.docking import DockingCheck, DockingDemos, DockingWorld
from vmp.datasets.docking import make_demos as make_docking_demos
from vmp.datasets.leader_follower import LeaderDemos, bimanual_demos, board_wiping_demos, rigid_demos
from vmp.datasets.obstacles import (
    ObstacleCheck,
    ObstacleDemos,
    ObstacleWorld,
    line_trajectories,
)
from vmp.datasets.obstacles import make_demos as make_obstacle_demos
from vmp.datasets.wiping import WipingTruth, wiping_demo

__all__ = [
    "DockingCheck",
    "DockingDemos",
    "DockingWorld",
    "LeaderDemos",
    "ObstacleCheck",
    "ObstacleDemos",
    "ObstacleWorld",
    "WipingTruth",
    "bimanual_demos",
    "board_wiping_demos",
    "line_trajectories",
    "make_docking_demos",
    "make_obstacle_demos",
    "rigid_demos",
    "wiping_demo",
]
