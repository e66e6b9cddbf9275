"""A local via-point planner: via-points that keep a VMP's motion clear of obstacles (thesis sec. 6.2.1).

The thesis's future work: rules that place via-points so that a demonstrated motion keeps a
margin from obstacles, using the VMP's own re-planning. The rule here: sample the motion's mean,
find the point that comes closest to (or deepest into) an obstacle, and add a via-point at that
phase, pushed along the direction from the obstacle's centre to that point until it is
``margin`` (times ``overshoot``) outside the surface; re-plan and repeat until every point keeps
the margin or ``max_via_points`` are placed. The motion keeps going round an obstacle on the
side it already passes, so it does not jump to the other side of the obstacle.

Obstacles are spheres (discs in 2-D): :class:`Spheres`. Via-points go in through the
elementary trajectory by default (``mode``), so the mean passes exactly through each pushed
point and the shape between them stays the demonstrated one.

Example:
    >>> plan = place_via_points(vmp, Spheres(centres, radii), margin=0.05)
    >>> plan.clear, len(plan.via_points)
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from vmp._validate import finite_array
from vmp.exceptions import ConfigError, ShapeError, ViaPointError
from vmp.viapoint import ViaPoint
from vmp.vmp import VMP


@dataclass(frozen=True)
class Spheres:
    """Spherical obstacles (discs in 2-D).

    Attributes:
        centres: (n, n_dims) centres.
        radii: (n,) radii, > 0.
    """

    centres: np.ndarray
    radii: np.ndarray

    def __post_init__(self) -> None:
        centres = finite_array("obstacle centres", self.centres, ndim=2)
        radii = np.atleast_1d(finite_array("obstacle radii", self.radii))
        if radii.shape != (centres.shape[0],):
            raise ShapeError(
                f"need one radius per centre ({centres.shape[0]}), got radii of shape {radii.shape}"
            )
        if np.any(radii <= 0):
            raise ConfigError(f"obstacle radii must be > 0, got {radii.tolist()}")
        object.__setattr__(self, "centres", centres)
        object.__setattr__(self, "radii", radii)

    def gaps(self, points: npt.ArrayLike) -> np.ndarray:
        """(m, n) distance of each of (m, n_dims) points from each obstacle's surface (< 0: inside)."""
        y = np.asarray(points, dtype=float)
        return np.linalg.norm(y[:, None, :] - self.centres[None], axis=2) - self.radii[None]


@dataclass(frozen=True)
class Plan:
    """What :func:`place_via_points` did.

    Attributes:
        via_points: The placed via-points, in the order they were placed (each is also on the VMP).
        clear: Whether the final mean keeps ``margin`` from every obstacle.
        min_gap: The final mean's smallest distance from an obstacle's surface.
        gaps: The smallest gap before the first and after each placed via-point.
    """

    via_points: tuple[ViaPoint, ...]
    clear: bool
    min_gap: float
    gaps: tuple[float, ...]


def place_via_points(
    vmp: VMP,
    obstacles: Spheres,
    margin: float,
    max_via_points: int = 6,
    n_points: int = 200,
    overshoot: float = 3.0,
    protected: float = 0.02,
    mode: str = "elementary",
) -> Plan:
    """Add via-points to ``vmp`` (in place) until its mean keeps ``margin`` from every obstacle.

    Args:
        vmp: A fitted VMP with its start, goal and via-points set.
        obstacles: The obstacles, in the VMP's units and dimensions.
        margin: Distance to keep from every surface (>= 0).
        max_via_points: Most via-points to place (>= 1).
        n_points: Phases at which the mean is checked, evenly spaced in [0, 1].
        overshoot: A via-point is put ``overshoot * margin`` outside the surface (>= 1), so the
            path between it and its neighbours keeps the margin more often.
        protected: Via-points stay this far in phase from the start (x = 1) and goal (x = 0).
        mode: How the via-points go in (see :meth:`VMP.add_via_point`).

    Returns:
        The plan; ``clear`` is False when ``max_via_points`` did not suffice (the via-points
        placed stay on the VMP, so the user sees how far it got).

    Raises:
        ConfigError: A setting is out of range, or the start or goal lies within ``margin``.
        ShapeError: The obstacles' dimension differs from the VMP's.
    """
    _check(vmp, obstacles, margin, max_via_points, n_points, overshoot, protected)
    x = np.linspace(1.0, 0.0, n_points)
    ends = obstacles.gaps(vmp.mean(np.array([1.0, 0.0]))).min(axis=1)
    if np.any(ends < margin):
        raise ConfigError(
            f"the start or the goal is within the margin {margin:g} of an obstacle (gaps {ends.round(4).tolist()}): "
            "no via-point can clear it"
        )
    placed: list[ViaPoint] = []
    path = vmp.mean(x)
    gap = obstacles.gaps(path)
    history = [float(gap.min())]
    inner = (x < 1.0 - protected) & (x > protected)
    while history[-1] < margin and len(placed) < max_via_points:
        i, k = np.unravel_index(np.argmin(np.where(inner[:, None], gap, np.inf)), gap.shape)
        point = _pushed(path[i], obstacles, int(k), overshoot * margin)
        via = ViaPoint(float(x[i]), point)
        try:
            vmp.add_via_point(via, mode)
        except ViaPointError:
            break  # the VMP cannot pass there (the VMP is unchanged): report what was reached
        placed.append(via)
        path = vmp.mean(x)
        gap = obstacles.gaps(path)
        history.append(float(gap.min()))
    return Plan(tuple(placed), history[-1] >= margin, history[-1], tuple(history))


def _pushed(point: np.ndarray, obstacles: Spheres, k: int, outside: float) -> np.ndarray:
    """``point`` moved along the ray from obstacle k's centre until it is ``outside`` beyond every surface.

    Beyond obstacle k the ray may enter a neighbour that overlaps it; the point then goes on
    along the ray, round the cluster, in steps of a tenth of the smallest radius.
    """
    offset = point - obstacles.centres[k]
    norm = float(np.linalg.norm(offset))
    direction = offset / norm if norm > 1e-12 else np.eye(len(point))[1 % len(point)]
    distance = obstacles.radii[k] + outside
    step = 0.1 * float(obstacles.radii.min())
    reach = distance + 2.0 * float(obstacles.radii.sum()) + outside
    while distance < reach:
        target = obstacles.centres[k] + direction * distance
        if obstacles.gaps(target[None]).min() >= outside:
            return target
        distance += step
    return obstacles.centres[k] + direction * distance


def _check(
    vmp: VMP,
    obstacles: Spheres,
    margin: float,
    max_via_points: int,
    n_points: int,
    overshoot: float,
    protected: float,
) -> None:
    if obstacles.centres.shape[1] != vmp.n_dims:
        raise ShapeError(
            f"the obstacles are {obstacles.centres.shape[1]}-D but the VMP has {vmp.n_dims} dims"
        )
    if not (np.isfinite(margin) and margin >= 0):
        raise ConfigError(f"margin must be finite and >= 0, got {margin!r}")
    for name, value, low in (("max_via_points", max_via_points, 1), ("n_points", n_points, 3)):
        if not isinstance(value, int) or isinstance(value, bool) or value < low:
            raise ConfigError(f"{name} must be an integer >= {low}, got {value!r}")
    if not (np.isfinite(overshoot) and overshoot >= 1):
        raise ConfigError(f"overshoot must be finite and >= 1, got {overshoot!r}")
    if not 0 <= protected < 0.5:
        raise ConfigError(f"protected must be in [0, 0.5), got {protected!r}")
