"""Which of a chapter-5 task's two moving things leads, decided from demonstrations (sec. 6.2.3).

Each task's demonstrations are generated where its two things are in the task's scene, seeded,
six of them, and :func:`vmp.leader.decide_leader` compares the spreads:

* bimanual carrying: the left and the right hand (:func:`vmp.datasets.bimanual_demos` from the
  hands' home poses, the right hand's grip kept in the left hand's frame, its wrist angle on
  the grip varying): the left hand leads;
* board wiping: the hand (the sponge's position) and the board
  (:func:`vmp.datasets.board_wiping_demos` from the board's home pose, the task's 5 cm stroke):
  the board leads;
* docking: the target and the hand (:func:`~app.sim.leader_follower.docking_demo` onto targets
  drawn up to 8 cm and 0.4 rad about the task's target, the hand starting at home). Both spreads
  come out alike and the choice is undecided: a still target gives the criterion nothing to
  tell the frames apart with. The thesis makes the target the leader for another reason: it is
  the thing the robot does not control (sec. 5.1).

Compliant wiping has no second moving thing (its board stands still): asking raises.
"""

from __future__ import annotations

import functools

import numpy as np

from app.sim.controller import site_pose
from app.sim.leader_follower import default_docking_target, docking_demo
from app.sim.live_tasks import LIVE_TASK_NAMES, LiveTaskName, task_scene
from app.sim.scene import Scene
from app.sim.wiping import BOARD_POSE
from vmp import quaternion as quat
from vmp.ccmp import to_leader_frame
from vmp.datasets import bimanual_demos, board_wiping_demos
from vmp.exceptions import ConfigError
from vmp.leader import LeaderChoice, PairDemonstration, decide_leader

#: Tasks whose leader is decided here.
DECIDABLE: tuple[LiveTaskName, ...] = ("docking", "board-wiping", "bimanual")
#: Demonstrations generated per task.
N_DEMOS = 6


def task_demos(
    name: LiveTaskName, robot: str | None = None, seed: int = 0
) -> tuple[list[PairDemonstration], tuple[str, str]]:
    """:data:`N_DEMOS` generated demonstrations of task ``name``'s two moving things.

    Args:
        name: One of :data:`DECIDABLE`.
        robot: The robot whose scene of the task anchors them (None: the humanoid).
        seed: Seed of the generator.

    Returns:
        The (t, a, b) triples in the world and the names of a and b.

    Raises:
        ConfigError: ``name`` is not in :data:`DECIDABLE`.
        SceneError: The robot has no scene for the task.
    """
    if name not in DECIDABLE:
        raise ConfigError(
            f"task {name!r} has no two moving things to choose a leader between (its board stands "
            f"still); tasks with a leader to decide: {', '.join(DECIDABLE)}"
        )
    scene_name = task_scene(name, robot)
    if name == "board-wiping":  # the board's home pose is the scene's
        data = board_wiping_demos(N_DEMOS, seed, board_start=BOARD_POSE, amplitude=0.05)
        return list(data.demos), data.names
    scene = Scene.load(scene_name)  # a scene of its own: the live one is not touched
    if name == "bimanual":
        left, right = site_pose(scene, "left"), site_pose(scene, "right")
        data = bimanual_demos(N_DEMOS, seed, left_start=left, grip=to_leader_frame(left, right))
        return list(data.demos), data.names
    rng = np.random.default_rng(seed)
    target, hand = default_docking_target(scene), site_pose(scene, "right")
    demos: list[PairDemonstration] = []
    for _ in range(N_DEMOS):
        position = target[:3] + rng.uniform(-0.08, 0.08, 3)
        orientation = quat.multiply(quat.exp(rng.uniform(-0.4, 0.4, 3)), target[3:])
        demos.append(docking_demo(hand, np.concatenate([position, orientation]), 3.0 * rng.uniform(0.9, 1.1)))
    return demos, ("target", "hand")


@functools.cache
def decide_task_leader(name: LiveTaskName, robot: str | None = None) -> LeaderChoice:
    """The leader of task ``name`` from :func:`task_demos` (seed 0), with the evidence; computed
    once per task and robot (it loads the task's scene and generates its demonstrations).

    Raises:
        ConfigError: ``name`` is not in :data:`DECIDABLE`.
        SceneError: The robot has no scene for the task.
    """
    demos, names = task_demos(name, robot)
    return decide_leader(demos, names)


assert set(DECIDABLE) <= set(LIVE_TASK_NAMES)
