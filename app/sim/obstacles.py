"""A scene's obstacles as spheres, for the via-point planner (:mod:`vmp.planner`).

Obstacles are the geoms whose own name or whose body's name starts with :data:`OBSTACLE_PREFIX`
(the pick-and-place scene's ``obstacle`` body, say): a scene of one's own marks its obstacles
by naming them so. Each geom is covered by spheres that contain it, in world coordinates:

- a sphere is itself;
- a box is cut along its longest side into near-cubic cells, each inside its bounding sphere;
- a capsule or cylinder gets spheres along its axis, at most its radius r apart, of radius
  hypot(r, spacing / 2), so the side between two centres (and a cylinder's rims) is inside;
- an ellipsoid or a mesh gets its bounding sphere (MuJoCo's ``geom_rbound``).
"""

from __future__ import annotations

import math

import mujoco
import numpy as np

from app.errors import ConflictError
from vmp.planner import Spheres

#: Geoms named so, or on a body named so, are obstacles.
OBSTACLE_PREFIX = "obstacle"

_GT = mujoco.mjtGeom


def obstacle_geoms(model: mujoco.MjModel) -> list[int]:
    """Ids of the model's obstacle geoms."""
    found = []
    for geom in range(model.ngeom):
        names = (model.geom(geom).name, model.body(model.geom_bodyid[geom]).name)
        if any(name.startswith(OBSTACLE_PREFIX) for name in names):
            found.append(geom)
    return found


def obstacle_spheres(model: mujoco.MjModel, data: mujoco.MjData) -> Spheres:
    """Spheres in [m], world frame, that contain every obstacle geom where ``data`` has it.

    Raises:
        ConflictError: The scene has no obstacle (no geom or body named ``obstacle...``).
    """
    geoms = obstacle_geoms(model)
    if not geoms:
        raise ConflictError(
            f"the scene has no obstacle: name its obstacle geoms or bodies '{OBSTACLE_PREFIX}...'"
        )
    mujoco.mj_kinematics(model, data)
    centres, radii = [], []
    for geom in geoms:
        local_centres, local_radii = _cover(model, geom)
        rotation = data.geom_xmat[geom].reshape(3, 3)
        centres.append(data.geom_xpos[geom] + local_centres @ rotation.T)
        radii.append(local_radii)
    return Spheres(np.concatenate(centres), np.concatenate(radii))


def _cover(model: mujoco.MjModel, geom: int) -> tuple[np.ndarray, np.ndarray]:
    """(k, 3) centres in the geom's frame and (k,) radii of spheres containing geom ``geom``."""
    kind, size = model.geom_type[geom], model.geom_size[geom]
    if kind == _GT.mjGEOM_SPHERE:
        return np.zeros((1, 3)), np.array([size[0]])
    if kind == _GT.mjGEOM_BOX:
        axis = int(np.argmax(size))
        others = np.delete(size, axis)
        cells = max(1, math.ceil(size[axis] / others.max()))
        half = size[axis] / cells
        offsets = (np.arange(cells) + 0.5) * 2.0 * half - size[axis]
        centres = np.zeros((cells, 3))
        centres[:, axis] = offsets
        radius = float(np.sqrt(half**2 + np.sum(others**2)))
        return centres, np.full(cells, radius)
    if kind in (_GT.mjGEOM_CAPSULE, _GT.mjGEOM_CYLINDER):
        radius, half_length = size[0], size[1]
        count = max(2, math.ceil(2.0 * half_length / radius) + 1)
        centres = np.zeros((count, 3))
        centres[:, 2] = np.linspace(-half_length, half_length, count)
        spacing = 2.0 * half_length / (count - 1)  # the side midway between two centres is covered
        return centres, np.full(count, float(np.hypot(radius, spacing / 2.0)))
    return np.zeros((1, 3)), np.array([model.geom_rbound[geom]])
