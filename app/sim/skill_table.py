"""A task-space skill sampled once on a fine phase grid, for cheap per-tick queries.

The real-time loop needs the skill's mean pose and velocity at one phase per control tick; the
general :meth:`~vmp.taskspace.TaskSpaceVMP.mean` path (basis, elementary trajectory and
orientation model for an array of phases) costs more than the IK and the physics of the tick
together. A :class:`SkillTable` evaluates both on :data:`GRID_POINTS` phases when it is built
(once per skill, via-point or re-plan) and interpolates linearly between the two neighbours of
a phase (the quaternion normalised after the interpolation). With 4097 points the grid step
is 2.4e-4 in phase: the interpolation error is below 1e-7 m for the studio's skills.
"""

from __future__ import annotations

import numpy as np

from vmp.taskspace import TaskSpaceVMP

#: Phases sampled, from 0 to 1.
GRID_POINTS = 4097


class SkillTable:
    """Mean pose and velocity of ``skill`` at any phase, interpolated on a fine grid.

    Args:
        skill: The skill; a later change to it is not seen (build a new table).
        points: Grid size (>= 2).
    """

    def __init__(self, skill: TaskSpaceVMP, points: int = GRID_POINTS) -> None:
        grid = np.linspace(0.0, 1.0, points)
        poses = np.array(skill.mean(grid), dtype=float)  # (points, 7)
        flips = np.cumprod(np.where(np.sum(poses[1:, 3:] * poses[:-1, 3:], axis=1) < 0.0, -1.0, 1.0))
        poses[1:, 3:] *= flips[:, None]  # one hemisphere along the grid: no sign jump to blend across
        self._poses = poses
        self._velocities = np.array(skill.velocity(grid), dtype=float)  # (points, 6)
        self._last = points - 1
        self.duration = float(skill.duration)

    def _where(self, x: float) -> tuple[int, float]:
        u = min(max(x, 0.0), 1.0) * self._last
        i = min(int(u), self._last - 1)
        return i, u - i

    def pose(self, x: float) -> np.ndarray:
        """(7,) mean pose [x, y, z, qw, qx, qy, qz] at phase ``x`` (clipped to [0, 1])."""
        i, w = self._where(x)
        pose = (1.0 - w) * self._poses[i] + w * self._poses[i + 1]
        pose[3:] /= np.linalg.norm(pose[3:])
        return pose

    def velocity(self, x: float) -> np.ndarray:
        """(6,) mean linear [m/s] and angular [rad/s] velocity at phase ``x`` (nominal time)."""
        i, w = self._where(x)
        return (1.0 - w) * self._velocities[i] + w * self._velocities[i + 1]
