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

from app.errors import ConflictError
from app.service.skills import Skills
from app.service.views import ViaPointView
from app.sim.obstacles import obstacle_spheres
from app.sim.scene import Scene
from app.skills import ViaPointRecord
from vmp.exceptions import ConfigError
from vmp.planner import Spheres, place_via_points
from vmp.vmp import VMP

#: Distance in [m] the hand keeps from every obstacle's covering spheres by default.
DEFAULT_MARGIN = 0.03
#: Most via-points one "Avoid obstacles" places.
MAX_PLACED = 6
#: How the placed via-points go in: the mean passes exactly through them.
PLACED_MODE = "elementary"


@dataclass(frozen=True)
class Avoidance:
    """What "Avoid obstacles" did to a skill.

    Attributes:
        via_points: The stored via-points it placed (none when the motion was clear already).
        clear: Whether the skill's mean now keeps ``margin`` from every obstacle.
        gap_before: The mean's smallest distance in [m] from an obstacle before (< 0: inside).
        gap_after: The same after the placed via-points.
        margin: The distance in [m] it had to keep.
    """

    via_points: tuple[ViaPointView, ...]
    clear: bool
    gap_before: float
    gap_after: float
    margin: float


class ObstacleAvoidance:
    """Places via-points that keep stored skills clear of their scenes' obstacles; thread-safe.

    Args:
        skills: The skills it changes.
    """

    def __init__(self, skills: Skills) -> None:
        self._skills = skills
        self._spheres: dict[str, Spheres] = {}
        self._lock = threading.Lock()

    def obstacles(self, scene: str) -> Spheres:
        """The covering spheres of ``scene``'s obstacles (read once per scene: they do not move)."""
        with self._lock:
            if scene not in self._spheres:
                loaded = Scene.load(scene)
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
        for view in self._skills.via_points(skill_id):  # the planner moves none of the user's
            if view.position is not None:
                gap = float(obstacles.gaps([view.position]).min())
                if gap < margin:
                    raise ConflictError(
                        f"via-point {view.id} at phase {view.phase:.3f} lies {gap:.3f} m from an obstacle, "
                        f"within the margin {margin:g} m: move it out (or lower the margin) first"
                    )
        plan = place_via_points(position, obstacles, margin, MAX_PLACED, mode=PLACED_MODE)
        records = [
            ViaPointRecord(phase=v.x, position=tuple(v.y), mode=PLACED_MODE, source="planner")
            for v in plan.via_points
        ]
        views = self._skills.add_via_points(skill_id, records) if records else []
        return Avoidance(tuple(views), plan.clear, plan.gaps[0], plan.min_gap, float(margin))
