"""The chapter-5 tasks the live simulation runs instead of a skill: one registry, by name.

:data:`LIVE_TASKS` maps each :data:`LiveTaskName` to the scene it runs in and the factory of its
:class:`~app.sim.loop.Controller`; the REST schema, the studio's dropdown and the service take
their names from here. What a user can do to a running task beyond the loop's own commands is
declared by the capability Protocols below, checked with ``isinstance``: moving the leader
(:class:`LeaderControl`), releasing a dragged leader (:class:`LeaderRelease`) and adding a
via-point to the leader's skill (:class:`LeaderViaPoints`) and gripping the hand with the
studio's push tool (:class:`HandGrab`, every task).
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass
from types import MappingProxyType
from typing import Literal, Protocol, get_args, runtime_checkable

import numpy.typing as npt

from app.sim.leader_follower import BimanualTask, DockingTask
from app.sim.loop import Controller
from app.sim.scene import DEFAULT_ROBOT, Scene, SceneError
from app.sim.wiping import BoardWipingTask, CompliantWipingTask
from vmp.taskspace import PoseViaPoint

#: Names of the live tasks.
LiveTaskName = Literal["docking", "board-wiping", "bimanual", "compliant-wiping"]
LIVE_TASK_NAMES: tuple[LiveTaskName, ...] = get_args(LiveTaskName)


@dataclass(frozen=True)
class LiveTask:
    """A live task: the bundled scene it runs in and how to build its controller.

    Attributes:
        scene: Scene name (``Scene.load(scene)``).
        build: Builds the controller in a freshly loaded scene of that name.
        summary: One line for menus and ``--help``.
        periodic: Whether its motion repeats (its phase is then an angle in [rad], 2 pi a cycle).
        robots: The robots it runs on: each has the scene ``robot/scene`` (the humanoid: ``scene``)
            built for it (the task's objects where that robot reaches them).
    """

    scene: str
    build: Callable[[Scene], Controller]
    summary: str
    periodic: bool = False
    robots: tuple[str, ...] = (DEFAULT_ROBOT,)


#: The live tasks by name.
LIVE_TASKS: Mapping[LiveTaskName, LiveTask] = MappingProxyType(
    {
        "docking": LiveTask("reach", DockingTask, "dock the hand onto a target you drag (fig. 5.1)"),
        "board-wiping": LiveTask(
            "wiping", BoardWipingTask, "wipe a board you move and tilt (fig. 5.4)", periodic=True
        ),
        "bimanual": LiveTask(
            "bimanual",
            BimanualTask,
            "carry a board with both hands (fig. 5.9)",
            robots=(DEFAULT_ROBOT, "aloha"),
        ),
        "compliant-wiping": LiveTask(
            "wiping",
            CompliantWipingTask,
            "adaptive force control yielding to a push (sec. 5.2)",
            periodic=True,
        ),
    }
)
assert tuple(LIVE_TASKS) == LIVE_TASK_NAMES


def task_scene(name: LiveTaskName, robot: str | None = None) -> str:
    """The scene task ``name`` runs in on ``robot`` (None: the humanoid), e.g. ``"aloha/bimanual"``.

    Raises:
        SceneError: The task does not run on that robot (the message lists the robots it runs on).
    """
    task = LIVE_TASKS[name]
    robot = robot or DEFAULT_ROBOT
    if robot not in task.robots:
        raise SceneError(
            f"robot {robot!r} has no scene for the task {name!r}; it runs on: {', '.join(task.robots)}"
        )
    return task.scene if robot == DEFAULT_ROBOT else f"{robot}/{task.scene}"


@runtime_checkable
class LeaderControl(Protocol):
    """A task whose leader the user moves (docking target, board, leading hand)."""

    def set_leader_pose(self, pose: npt.ArrayLike) -> None:
        """Move the leader towards ``pose`` (7,) [x, y, z in m, qw, qx, qy, qz]."""


@runtime_checkable
class LeaderRelease(Protocol):
    """A task whose dragged leader returns to its own motion when released."""

    def release_leader(self) -> None:
        """End dragging the leader."""


@runtime_checkable
class LeaderViaPoints(Protocol):
    """A task whose leader plays a skill that takes online via-points."""

    def add_via_point(self, point: PoseViaPoint) -> None:
        """Add ``point`` to the leader's skill (re-planned from the current state)."""


@runtime_checkable
class HandGrab(Protocol):
    """A task whose hand a person grips and pulls (:class:`~app.sim.grip.HandGrip`)."""

    @property
    def gripped_body(self) -> int:
        """Id of the body the person's hand grips."""

    def grab_hand(self, displacement: npt.ArrayLike) -> None:
        """Grip the hand with a person's hand ``displacement`` (3,) [m] from where the grip started."""

    def release_hand(self) -> None:
        """Let go of the hand."""
