"""Docking between two U-shaped stations in the plane (thesis sec. 4.4.3, fig. 4.7).

A station is a U, 3 wide across its opening and 3.5 long along its heading theta, built from
three wall segments (the back and two sides) of thickness 0.2. Its centre is the middle of the
U; the opening faces theta. A task puts the start station's centre in [0, 1]^2 and the goal
station's in [11, 20]^2 (the ranges of the thesis author's code), both headings uniform on the
circle. The query is ``[x_s, y_s, cos theta_s, sin theta_s, x_g, y_g, cos theta_g, sin theta_g]``:
the thesis's angle enters as its unit vector so that the query is continuous across +-pi.
Success means both ends lie within 1.0 of the station centres and the trajectory's polyline
stays clear of every wall (closer than half the thickness counts as inside the wall; the
polyline, not only its points, so that no thin wall is stepped over).

The heading is not a third VMP dimension: a planar vehicle's heading follows the path's
tangent, and the walls already force the path to leave and enter along the openings.

The thesis's demonstrations were drawn by a person; ours come from a seeded demonstrator. It
leaves the start station straight through its opening, then turns towards the goal either way
round the station (left or right), passing via-points on a circle of radius 3.5-4.5 about the
centre in steps of 45 degrees until heading towards the goal; it approaches the goal station
likewise and enters straight. The longer way round is taken with probability
exp(-extra / 45 deg) against the shorter (both about equally often when the other station is
behind the opening: several modes; the via-points appear at thresholds: several models). A
cubic spline through the via-points, clamped along the headings, gives the path.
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
        wall_thickness: Wall thickness; a path closer than half of it to a wall's mid-line collides.
        start_range: Range of each start-centre coordinate.
        goal_range: Range of each goal-centre coordinate.
        end_tolerance: Largest distance of a trajectory end from its station centre.
        clearance: Distance from every wall mid-line the demonstrations keep beyond half the thickness.
        n_points: Points per trajectory.
        radius_range: Range of the radius of the via-point circle round a station.
        exit_range: Range of the distance from the centre of the straight exit (and entry) point.
    """

    width: float = 3.0
    length: float = 3.5
    wall_thickness: float = 0.2
    start_range: tuple[float, float] = (0.0, 1.0)
    goal_range: tuple[float, float] = (11.0, 20.0)
    end_tolerance: float = 1.0
    clearance: float = 0.5
    n_points: int = 100
    radius_range: tuple[float, float] = (3.5, 4.5)
    exit_range: tuple[float, float] = (2.75, 3.5)

    def __post_init__(self) -> None:
        if min(self.width, self.length, self.wall_thickness, self.end_tolerance) <= 0 or self.clearance < 0:
            raise ConfigError("width, length, wall_thickness and end_tolerance must be > 0, clearance >= 0")
        if self.n_points < 2:
            raise ConfigError(f"n_points must be >= 2, got {self.n_points}")

    @property
    def n_inputs(self) -> int:
        """Numbers per query: centre and heading unit vector of each station."""
        return 8

    def split(self, queries: npt.ArrayLike) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Start centres (m, 2), start headings (m,) in [rad], goal centres (m, 2), goal headings (m,)."""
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

    def walls(self, centres: np.ndarray, headings: np.ndarray) -> np.ndarray:
        """(m, 3, 2, 2) wall mid-line segments (wall, end, xy) of stations at centres (m, 2)."""
        x, y = self.length / 2, self.width / 2
        local = np.array([[[-x, -y], [-x, y]], [[-x, -y], [x, -y]], [[-x, y], [x, y]]])  # (3, 2, 2)
        c, s = np.cos(headings), np.sin(headings)
        rotation = np.stack([np.stack([c, -s], -1), np.stack([s, c], -1)], -2)  # (m, 2, 2)
        return centres[:, None, None] + np.einsum("mij,wej->mwei", rotation, local)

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
        """(m,) True where both ends lie within ``end_tolerance`` of the centres and no wall is hit."""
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
        trajectories: (M, n_points, 2) paths from the start centre to the goal centre.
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
    world: DockingWorld, centre: np.ndarray, heading: float, target: np.ndarray, rng: np.random.Generator
) -> tuple[list[np.ndarray], int]:
    """Via-points leaving a station towards ``target``: opening, exit, then round a circle; and the side."""
    radius, exit = rng.uniform(*world.radius_range), rng.uniform(*world.exit_range)
    direction = np.arctan2(*(target - centre)[::-1]) - heading
    turns = {side: (side * direction) % (2 * np.pi) for side in (1, -1)}  # turn needed each way
    extra = abs(turns[1] - turns[-1])
    longer = max(turns, key=lambda side: turns[side])
    side = longer if rng.random() < np.exp(-extra / _STEP) / (1 + np.exp(-extra / _STEP)) else -longer
    steps = int(np.ceil(max(turns[side] - np.pi / 2, 0.0) / _STEP))
    unit = np.array([np.cos(heading), np.sin(heading)])
    points = [centre, centre + 0.5 * exit * unit, centre + exit * unit]
    for k in range(1, steps + 1):
        angle = heading + side * k * _STEP
        points.append(centre + radius * np.array([np.cos(angle), np.sin(angle)]))
    return points, side if steps else 0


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
        leave, side_s = _round_station(world, c_s, a_s, c_g, generator)
        enter, side_g = _round_station(world, c_g, a_g, c_s, generator)
        points = np.array(leave + enter[::-1])
        chord = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(points, axis=0), axis=1))])
        ends = ((1, np.array([np.cos(a_s), np.sin(a_s)])), (1, -np.array([np.cos(a_g), np.sin(a_g)])))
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
            its trajectories start and end exactly at the station centres.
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
