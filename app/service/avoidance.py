""" "Avoid obstacles" (thesis sec. 6.2.1): the local via-point planner on a stored skill.

The planner (:func:`vmp.planner.place_via_points`) runs on a copy of the skill's position VMP
with its via-points, against the obstacles of the skill's scene (:mod:`app.sim.obstacles`);
the via-points it placed are then stored as ordinary via-points (source "planner", position
only, the orientation left to the skill) in one change, so the user can drag them like any
other and one undo removes them all.
"""

from __future__ import annotations

import threading
from dataclasses import dataclass

import numpy as np

from app.errors import ConflictError
from app.service.skills import Skills
from app.service.views import ViaPointView
from app.sim.kinematics import JointTrajectory, manipulability, solve_joint_trajectory
from app.sim.obstacles import obstacle_spheres
from app.sim.scene import Scene
from app.skills import ViaPointRecord
from vmp.exceptions import ConfigError, ViaPointError
from vmp.planner import Spheres, place_via_points
from vmp.taskspace import TaskSpaceVMP
from vmp.viapoint import ViaPoint
from vmp.vmp import VMP

#: Distance in [m] the hand keeps from every obstacle's covering spheres by default.
DEFAULT_MARGIN = 0.03
#: Most via-points one "Avoid obstacles" places.
MAX_PLACED = 6
#: How the placed via-points go in: the mean passes exactly through them.
PLACED_MODE = "elementary"
#: Poses of the motion at which the arm's reach is checked.
REACH_STEPS = 60
#: Most via-points placed to bring out-of-reach poses back into reach.
MAX_REACH_FIXES = 2


@dataclass(frozen=True)
class Reach:
    """How the skill's arm follows its motion (a task-space skill's IK along the path).

    Attributes:
        within_tolerance: Whether every checked pose is within the IK's tolerances.
        summary: The IK report's one-line summary (worst errors, out-of-reach spans).
        min_manipulability: Smallest Yoshikawa manipulability of the hand's position along the
            path [m^3 / rad^3]; near 0: close to a singularity.
        manipulability_phase: Its phase.
    """

    within_tolerance: bool
    summary: str
    min_manipulability: float
    manipulability_phase: float


@dataclass(frozen=True)
class Avoidance:
    """What "Avoid obstacles" did to a skill.

    Attributes:
        via_points: The stored via-points it placed (none when the motion was clear already).
        clear: Whether the skill's mean now keeps ``margin`` from every obstacle.
        gap_before: The mean's smallest distance in [m] from an obstacle before (< 0: inside).
        gap_after: The same after the placed via-points.
        margin: The distance in [m] it had to keep.
        reach: How the arm follows the new motion (None for a skill without an arm).
    """

    via_points: tuple[ViaPointView, ...]
    clear: bool
    gap_before: float
    gap_after: float
    margin: float
    reach: Reach | None = None


class ObstacleAvoidance:
    """Places via-points that keep stored skills clear of their scenes' obstacles; thread-safe.

    Args:
        skills: The skills it changes.
    """

    def __init__(self, skills: Skills) -> None:
        self._skills = skills
        self._scenes: dict[str, Scene] = {}
        self._spheres: dict[str, Spheres] = {}
        self._lock = threading.Lock()

    def _scene(self, scene: str) -> Scene:
        with self._lock:
            if scene not in self._scenes:
                self._scenes[scene] = Scene.load(scene)
            return self._scenes[scene]

    def obstacles(self, scene: str) -> Spheres:
        """The covering spheres of ``scene``'s obstacles (read once per scene: they do not move)."""
        loaded = self._scene(scene)
        with self._lock:
            if scene not in self._spheres:
                self._spheres[scene] = obstacle_spheres(loaded.model, loaded.data)
            return self._spheres[scene]

    def avoid(self, skill_id: int, margin: float = DEFAULT_MARGIN) -> Avoidance:
        """Place via-points until the skill's mean keeps ``margin`` [m] from every obstacle.

        Raises:
            ConflictError: The skill is not fitted, has no scene or a scene without obstacles,
                is not 3-D, or one of its via-points lies within ``margin`` of an obstacle.
            ConfigError: ``margin`` outside [0, 0.5] m, or the start or goal lies within it.
        """
        if not (isinstance(margin, (int, float)) and 0.0 <= margin <= 0.5):
            raise ConfigError(f"margin must be a distance in [0, 0.5] m, got {margin!r}")
        skill = self._skills.get(skill_id)
        if not skill.fitted:
            raise ConflictError(
                f"skill {skill_id} ({skill.name!r}) is not fitted: fit it from demonstrations first"
            )
        if skill.scene is None:
            raise ConflictError(
                f"skill {skill_id} ({skill.name!r}) has no scene whose obstacles it could avoid"
            )
        model = self._skills.model(skill_id)
        position = model if isinstance(model, VMP) else model.position
        if position.n_dims != 3:
            raise ConflictError(f"obstacles are 3-D; skill {skill_id} moves in {position.n_dims} dimensions")
        obstacles = self.obstacles(skill.scene)
        stored = self._skills.via_points(skill_id)
        for view in stored:  # the planner moves none of the user's
            if view.position is not None:
                gap = float(obstacles.gaps([view.position]).min())
                if gap < margin:
                    raise ConflictError(
                        f"via-point {view.id} at phase {view.phase:.3f} lies {gap:.3f} m from an obstacle, "
                        f"within the margin {margin:g} m: move it out (or lower the margin) first"
                    )
        plan = place_via_points(position, obstacles, margin, MAX_PLACED, mode=PLACED_MODE)
        placed, reach = list(plan.via_points), None
        if isinstance(model, TaskSpaceVMP) and skill.arm is not None:
            taken = {
                1.0,
                0.0,
                *(view.phase for view in stored),
                *(v.x for v in placed),
            }
            placed_for_reach, reach = self._follow(
                self._scene(skill.scene), skill.arm, model, obstacles, margin, taken
            )
            placed += placed_for_reach
        records = [
            ViaPointRecord(phase=v.x, position=tuple(v.y), mode=PLACED_MODE, source="planner") for v in placed
        ]
        views = self._skills.add_via_points(skill_id, records) if records else []
        gap_after = float(obstacles.gaps(position.mean(np.linspace(1.0, 0.0, 200))).min())
        return Avoidance(tuple(views), gap_after >= margin, plan.gaps[0], gap_after, float(margin), reach)

    @staticmethod
    def _follow(
        scene: Scene, arm: str, model: TaskSpaceVMP, obstacles: Spheres, margin: float, taken: set[float]
    ) -> tuple[list[ViaPoint], Reach]:
        """Check ``arm`` along ``model``'s motion; place via-points (on ``model``) where it is out of
        reach. Returns them and the final check."""
        placed: list[ViaPoint] = []
        trajectory = _joint_trajectory(scene, arm, model)
        for _ in range(MAX_REACH_FIXES):
            # a span holding a via-point is out of reach because of it: only its owner can move it
            runs = [
                run
                for run in trajectory.report.out_of_reach
                if not any(run.last_phase <= phase <= run.first_phase for phase in taken)
            ]
            if not runs:
                break
            worst = max(runs, key=lambda run: run.distance)
            i = int(np.argmin(np.abs(trajectory.phase - worst.phase)))
            reached = trajectory.poses[i, :3]
            if float(obstacles.gaps(reached[None]).min()) < margin:
                break  # pulling the pose into reach would bring it near an obstacle
            via = ViaPoint(float(worst.phase), reached)
            try:
                model.position.add_via_point(via, PLACED_MODE)
            except ViaPointError:
                break
            placed.append(via)
            taken.add(via.x)
            trajectory = _joint_trajectory(scene, arm, model)
        values = manipulability(scene, arm, trajectory.positions)
        lowest = int(np.argmin(values))
        reach = Reach(
            trajectory.report.within_tolerance,
            trajectory.report.summary(),
            float(values[lowest]),
            float(trajectory.phase[lowest]),
        )
        return placed, reach


def _joint_trajectory(scene: Scene, arm: str, model: TaskSpaceVMP) -> JointTrajectory:
    """IK of ``model``'s mean poses at :data:`REACH_STEPS` phases for ``arm``."""
    x = np.linspace(1.0, 0.0, REACH_STEPS)
    return solve_joint_trajectory(scene, arm, model.mean(x), (1.0 - x) * model.duration, x)
