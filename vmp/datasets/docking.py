"""Docking between two U-shaped stations in the plane (thesis sec. 4.4.3, fig. 4.7).

A station is a U, 3 wide across its opening and 3.5 long along its heading theta, built from
three wall segments (the back and two sides) of thickness 0.2; the opening faces theta. Its
position is its docking point, on the U's axis 0.75 in front of the back wall's mid-line, so a
path runs 2.75 along the U between its side walls (2.8 apart) before it is out: the thesis's
"we need an accurate trajectory to guarantee that there is no collision when leaving the start
or approaching the goal". A task puts the start station's docking point in [0, 1]^2 and the
goal station's in [11, 20]^2 (the ranges of the thesis author's code), both headings uniform on
the circle. The query is ``[x_s, y_s, cos theta_s, sin theta_s, x_g, y_g, cos theta_g, sin theta_g]``:
the thesis's angle enters as its unit vector so that the query is continuous across +-pi.
Success means both ends lie within 1.0 of the docking points and the trajectory's polyline
stays clear of every wall (closer than half the thickness counts as inside the wall; the
polyline, not only its points, so that no thin wall is stepped over).

The heading is not a third VMP dimension: a planar vehicle's heading follows the path's
tangent, and the walls already force the path to leave and enter along the openings.

The thesis's demonstrations were drawn by a person; ours come from a seeded demonstrator that
varies as a hand does. It leaves the start station straight, but aimed up to 0.3 rad (17 deg)
off the station's axis, to an exit point 3.5-5.0 from the docking point; then turns towards the
goal either way round the station (left or right), passing via-points on a circle of radius
4.25-6.0 about the docking point in steps of 45 degrees until heading towards the goal; it
approaches the goal station likewise and enters straight. The longer way round is taken with
probability exp(-extra / 45 deg) against the shorter (both about equally often when the other
station is behind the opening: several modes; the via-points appear at thresholds: several
models). A cubic spline through the via-points, clamped along the aimed directions, gives the
path; a path closer than the clearance to a wall is redrawn. The aim, exit and radius are drawn
afresh for each demonstration and do not depend on the task: copying a neighbour's path
carries its aim error, while a regression averages it away.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import numpy.typing as npt
import scipy.interpolate

from vmp._validate import SeedLike, as_generator, finite_array
from vmp.datasets.obstacles import line_trajectories
from vmp.exceptions import ConfigError, ShapeError
from vmp.vmp import VMP

_STEP = np.pi / 4  # via-points every 45 degrees round a station


@dataclass(frozen=True)
class DockingWorld:
    """Station geometry, task ranges and habits of the demonstrator.

    Attributes:
        width: Station width across the opening (outer), in the query's length units.
        length: Station length along its heading (outer).
        depth: Distance of the docking point in front of the back wall's mid-line, on the axis.
        wall_thickness: Wall thickness; a path closer than half of it to a wall's mid-line collides.
        start_range: Range of each start docking-point coordinate.
        goal_range: Range of each goal docking-point coordinate.
        end_tolerance: Largest distance of a trajectory end from its docking point.
        clearance: Distance from every wall mid-line the demonstrations keep beyond half the thickness.
        n_points: Points per trajectory.
        radius_range: Range of the radius of the via-point circle round a docking point.
        exit_range: Range of the distance of the straight exit (and entry) point from the docking point.
        aim_spread: Largest angle [rad] between the straight exit (and entry) and the station's axis.
    """

    width: float = 3.0
    length: float = 3.5
    depth: float = 0.75
    wall_thickness: float = 0.2
    start_range: tuple[float, float] = (0.0, 1.0)
    goal_range: tuple[float, float] = (11.0, 20.0)
    end_tolerance: float = 1.0
    clearance: float = 0.5
    n_points: int = 100
    radius_range: tuple[float, float] = (4.25, 6.0)
    exit_range: tuple[float, float] = (3.5, 5.0)
    aim_spread: float = 0.3

    def __post_init__(self) -> None:
        if min(self.width, self.length, self.wall_thickness, self.end_tolerance) <= 0 or self.clearance < 0:
            raise ConfigError("width, length, wall_thickness and end_tolerance must be > 0, clearance >= 0")
        if not self.wall_thickness / 2 + self.clearance < self.depth < self.length:
            raise ConfigError(
                f"depth must lie between half the wall thickness plus the clearance and the length, "
                f"got {self.depth}"
            )
        if self.n_points < 2:
            raise ConfigError(f"n_points must be >= 2, got {self.n_points}")

    @property
    def n_inputs(self) -> int:
        """Numbers per query: docking point and heading unit vector of each station."""
        return 8

    def split(self, queries: npt.ArrayLike) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Start docking points (m, 2), start headings (m,) [rad], goal points (m, 2), goal headings (m,)."""
        q = np.atleast_2d(finite_array("queries", queries))
        if q.ndim != 2 or q.shape[1] != self.n_inputs:
            raise ShapeError(f"docking queries must have shape (m, {self.n_inputs}), got {q.shape}")
        return q[:, 0:2], np.arctan2(q[:, 3], q[:, 2]), q[:, 4:6], np.arctan2(q[:, 7], q[:, 6])

    def sample_queries(self, n: int, rng: SeedLike = None) -> np.ndarray:
        """(n, 8) random tasks."""
        generator = as_generator(rng)
        starts = generator.uniform(*self.start_range, (n, 2))
        goals = generator.uniform(*self.goal_range, (n, 2))
        a, b = generator.uniform(-np.pi, np.pi, (2, n))
        return np.column_stack([starts, np.cos(a), np.sin(a), goals, np.cos(b), np.sin(b)])

    def walls(self, docks: np.ndarray, headings: np.ndarray) -> np.ndarray:
        """(m, 3, 2, 2) wall mid-line segments (wall, end, xy) of stations docking at docks (m, 2)."""
        b, f, y = -self.depth, self.length - self.depth, self.width / 2
        local = np.array([[[b, -y], [b, y]], [[b, -y], [f, -y]], [[b, y], [f, y]]])  # (3, 2, 2)
        c, s = np.cos(headings), np.sin(headings)
        rotation = np.stack([np.stack([c, -s], -1), np.stack([s, c], -1)], -2)  # (m, 2, 2)
        return docks[:, None, None] + np.einsum("mij,wej->mwei", rotation, local)

    def wall_distance(self, queries: npt.ArrayLike, trajectories: npt.ArrayLike) -> np.ndarray:
        """(m,) smallest distance between each trajectory's polyline (m, n, 2) and a wall mid-line."""
        c_s, a_s, c_g, a_g = self.split(queries)
        walls = np.concatenate([self.walls(c_s, a_s), self.walls(c_g, a_g)], axis=1)  # (m, 6, 2, 2)
        y = np.asarray(trajectories, dtype=float)
        p, q = y[:, :-1, None], y[:, 1:, None]  # (m, n-1, 1, 2) path segments
        a, b = walls[:, None, :, 0], walls[:, None, :, 1]  # (m, 1, 6, 2) wall segments
        ends = [
            _point_segment(p, a, b),
            _point_segment(q, a, b),
            _point_segment(a, p, q),
            _point_segment(b, p, q),
        ]
        crossing = (_cross(q - p, a - p) * _cross(q - p, b - p) < 0) & (
            _cross(b - a, p - a) * _cross(b - a, q - a) < 0
        )
        distance = np.where(crossing, 0.0, np.minimum.reduce(ends))  # (m, n-1, 6)
        return np.asarray(distance.min(axis=(1, 2)))

    def success(self, queries: npt.ArrayLike, trajectories: npt.ArrayLike) -> np.ndarray:
        """(m,) True where both ends lie within ``end_tolerance`` of the docking points and no wall is hit."""
        c_s, _, c_g, _ = self.split(queries)
        y = np.asarray(trajectories, dtype=float)
        ends = (np.linalg.norm(y[:, 0] - c_s, axis=1) <= self.end_tolerance) & (
            np.linalg.norm(y[:, -1] - c_g, axis=1) <= self.end_tolerance
        )
        return np.asarray(ends & (self.wall_distance(queries, y) > self.wall_thickness / 2))


def _cross(u: np.ndarray, v: np.ndarray) -> np.ndarray:
    return u[..., 0] * v[..., 1] - u[..., 1] * v[..., 0]


def _point_segment(point: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Distance of points to segments a-b (broadcast over leading axes, last axis xy)."""
    ab = b - a
    t = np.clip(((point - a) * ab).sum(-1) / np.maximum((ab * ab).sum(-1), 1e-300), 0.0, 1.0)
    return np.asarray(np.linalg.norm(point - a - t[..., None] * ab, axis=-1))


@dataclass(frozen=True)
class DockingDemos:
    """Demonstrations of the seeded demonstrator, one per task.

    Attributes:
        queries: (M, 8) tasks.
        trajectories: (M, n_points, 2) paths from the start docking point to the goal's.
        sides: (M, 2) way round the start and the goal station, each seen leaving it (the goal
            along the reversed path): 1 counter-clockwise, -1 clockwise, 0 straight out.
    """

    queries: np.ndarray
    trajectories: np.ndarray
    sides: np.ndarray

    def as_demos(self, duration: float = 1.0) -> list[tuple[np.ndarray, np.ndarray]]:
        """``(t, y)`` pairs for :meth:`vmp.VMP.demo_weights`, t over ``duration`` in [s]."""
        t = np.linspace(0.0, duration, self.trajectories.shape[1])
        return [(t, y) for y in self.trajectories]


def _round_station(
    world: DockingWorld, dock: np.ndarray, heading: float, target: np.ndarray, rng: np.random.Generator
) -> tuple[list[np.ndarray], int, np.ndarray]:
    """Via-points leaving a station towards ``target``, the side, and the (2,) aimed exit direction.

    The via-points are the docking point, two on the aimed exit, then some round a circle.
    """
    radius, exit = rng.uniform(*world.radius_range), rng.uniform(*world.exit_range)
    direction = np.arctan2(*(target - dock)[::-1]) - heading
    turns = {side: (side * direction) % (2 * np.pi) for side in (1, -1)}  # turn needed each way
    extra = abs(turns[1] - turns[-1])
    longer = max(turns, key=lambda side: turns[side])
    side = longer if rng.random() < np.exp(-extra / _STEP) / (1 + np.exp(-extra / _STEP)) else -longer
    steps = int(np.ceil(max(turns[side] - np.pi / 2, 0.0) / _STEP))
    aim = heading + rng.uniform(-world.aim_spread, world.aim_spread)
    unit = np.array([np.cos(aim), np.sin(aim)])
    points = [dock, dock + 0.5 * exit * unit, dock + exit * unit]
    for k in range(1, steps + 1):
        angle = heading + side * k * _STEP
        points.append(dock + radius * np.array([np.cos(angle), np.sin(angle)]))
    return points, side if steps else 0, unit


def make_demos(world: DockingWorld, n: int, rng: SeedLike = None) -> DockingDemos:
    """``n`` random tasks with one collision-free demonstration each (colliding paths are redrawn).

    Args:
        world: Geometry and habits.
        n: Number of demonstrations.
        rng: Seed or generator; the same seed gives the same demonstrations.
    """
    generator = as_generator(rng)
    queries: list[np.ndarray] = []
    paths: list[np.ndarray] = []
    sides: list[tuple[int, int]] = []
    while len(queries) < n:
        query = world.sample_queries(1, generator)
        c_s, a_s, c_g, a_g = (v[0] for v in world.split(query))
        leave, side_s, out = _round_station(world, c_s, a_s, c_g, generator)
        enter, side_g, into = _round_station(world, c_g, a_g, c_s, generator)
        points = np.array(leave + enter[::-1])
        chord = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(points, axis=0), axis=1))])
        ends = ((1, out), (1, -into))
        path = scipy.interpolate.CubicSpline(chord, points, bc_type=ends)(
            np.linspace(0, chord[-1], world.n_points)
        )
        if world.wall_distance(query, path[None])[0] <= world.wall_thickness / 2 + world.clearance:
            continue
        queries.append(query[0])
        paths.append(path)
        sides.append((side_s, side_g))
    return DockingDemos(np.stack(queries), np.stack(paths), np.array(sides, dtype=int))


class DockingCheck:
    """Success check of the task for a line-elementary VMP, batched (a ``SuccessCheck``).

    Args:
        vmp: The VMP whose weights the generalizer predicts ("linear" elementary, 2 dims);
            its trajectories start and end exactly at the docking points.
        world: Task geometry.
    """

    def __init__(self, vmp: VMP, world: DockingWorld) -> None:
        if vmp.n_dims != 2:
            raise ConfigError(f"docking is planar: the VMP needs 2 dims, got {vmp.n_dims}")
        self.vmp, self.world = vmp, world

    def trajectories(self, queries: npt.ArrayLike, weights: npt.ArrayLike) -> np.ndarray:
        """(m, n_points, 2) trajectories for queries (m, 8) and weights (m, 2 * n_kernels)."""
        c_s, _, c_g, _ = self.world.split(queries)
        return line_trajectories(self.vmp, c_s, c_g, weights, self.world.n_points)

    def __call__(self, queries: np.ndarray, weights: np.ndarray) -> np.ndarray:
        """(m,) True where the trajectory docks out of the start and into the goal without a wall hit."""
        return self.world.success(queries, self.trajectories(queries, weights))
