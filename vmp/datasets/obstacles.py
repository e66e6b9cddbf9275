"""Random obstacle avoidance in the plane (thesis sec. 4.4.2, fig. 4.6).

A task places three discs of radius 2 with centres in [-5, 5]^2, a start in [-9, 0]^2 and a goal
in [0, 9]^2 inside the workspace [-10, 10]^2 (the ranges of the thesis author's code). Its query
is ``[c_1 | c_2 | c_3 | start | goal]`` (10 numbers), the layout a one-branch-per-obstacle trunk
expects. Success means the trajectory, sampled at 100 points, has no point inside a disc and
none outside the workspace (the tablet the thesis's demonstrations were drawn on; without it a
detour far round everything would count).

The thesis's demonstrations were drawn by a person; ours come from a seeded demonstrator. It
offsets the start-goal line sideways by d(s) = a sin(pi s) + b sin(2 pi s), s in [0, 1] from
start to goal, and knows three modes: pass left of the line (a > 1.5, "bends towards the top"),
right of it (a < -1.5, "towards the bottom") or close to it (|a| <= 1.5, S-bends allowed). It
picks a mode that admits a path clearing every disc by ``clearance`` (the author drew the discs
at radius 3 for radius-2 obstacles) with the habit ``mode_probabilities``, then, among that
mode's paths giving every disc as wide a berth as ``preferred_gap`` allows (a person keeps well
clear), one of the least-detour ones at random. Tasks where several modes are feasible get
different modes in different demonstrations (several modes); the least-detour path jumps when
an obstacle crosses the line (several models).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from vmp._validate import SeedLike, as_generator, finite_array
from vmp.exceptions import ConfigError, ShapeError
from vmp.vmp import VMP

#: Mode labels of the demonstrator.
MODES: tuple[str, ...] = ("right", "direct", "left")  # index = label + 1


def line_trajectories(
    vmp: VMP, starts: npt.ArrayLike, goals: npt.ArrayLike, weights: npt.ArrayLike, n_points: int
) -> np.ndarray:
    """Trajectories of a line-elementary VMP for per-row starts, goals and weights, at once.

    With start s, goal g and f(x) = psi(x)^T w, the VMP through s and g is exactly
    y(x) = g + (s - g) x + f(x) - f(1) x - f(0) (1 - x) (eq. 3.9 with a line for h); this equals
    ``set_start(s); set_goal(g); mean_for_weights(w, x)`` without rebuilding the VMP per row.

    Args:
        vmp: A VMP with the "linear" elementary trajectory (its via-points are ignored).
        starts: (m, n_dims) starts.
        goals: (m, n_dims) goals.
        weights: (m, n_dims * n_kernels) weights, dimension-major.
        n_points: Points per trajectory, at phases x = 1 (start) ... 0 (goal).

    Returns:
        (m, n_points, n_dims) positions.
    """
    if vmp.config.elementary != "linear":
        raise ConfigError(f"line_trajectories needs a 'linear' elementary VMP, got {vmp.config.elementary!r}")
    s, g, w = (
        finite_array(name, v, ndim=2)
        for name, v in (("starts", starts), ("goals", goals), ("weights", weights))
    )
    n_dims, n_kernels = vmp.n_dims, vmp.config.n_kernels
    if s.shape != g.shape or s.shape[1] != n_dims or w.shape != (s.shape[0], n_dims * n_kernels):
        raise ShapeError(
            f"need starts and goals (m, {n_dims}) and weights (m, {n_dims * n_kernels}), got "
            f"{s.shape}, {g.shape} and {w.shape}"
        )
    x = np.linspace(1.0, 0.0, n_points)
    stacked = w.reshape(-1, n_dims, n_kernels)  # (m, D, N)
    f = np.einsum("xk,mdk->mxd", vmp.basis(x), stacked)  # (m, n, D)
    f_start = np.einsum("k,mdk->md", vmp.basis(np.array([1.0]))[0], stacked)[:, None]  # (m, 1, D)
    f_goal = np.einsum("k,mdk->md", vmp.basis(np.array([0.0]))[0], stacked)[:, None]
    xs = x[None, :, None]
    return g[:, None] + (s - g)[:, None] * xs + f - f_start * xs - f_goal * (1.0 - xs)


@dataclass(frozen=True)
class ObstacleWorld:
    """Geometry of the task and habits of the demonstrator.

    Attributes:
        radius: Obstacle radius (thesis author's code: 2).
        clearance: Extra distance the demonstrations keep from every disc (drawn at radius 3).
        n_obstacles: Discs per task.
        centre_range: Range of each centre coordinate.
        start_range: Range of each start coordinate.
        goal_range: Range of each goal coordinate.
        workspace: Demonstrations stay inside [-workspace, workspace]^2.
        n_points: Points per trajectory (the collision check's 100).
        mode_probabilities: Habit of choosing right / direct / left among the feasible modes.
        direct_limit: Largest |a| of a "direct" path.
        preferred_gap: Gap from the discs' edges the demonstrator aims for where a mode allows it.
    """

    radius: float = 2.0
    clearance: float = 1.0
    n_obstacles: int = 3
    centre_range: tuple[float, float] = (-5.0, 5.0)
    start_range: tuple[float, float] = (-9.0, 0.0)
    goal_range: tuple[float, float] = (0.0, 9.0)
    workspace: float = 10.0
    n_points: int = 100
    mode_probabilities: tuple[float, float, float] = (0.2, 0.45, 0.35)
    direct_limit: float = 1.5
    preferred_gap: float = 3.0

    def __post_init__(self) -> None:
        if self.radius <= 0 or self.clearance < 0 or self.workspace <= 0 or self.direct_limit <= 0:
            raise ConfigError("radius, workspace and direct_limit must be > 0 and clearance >= 0")
        if self.n_obstacles < 1 or self.n_points < 2:
            raise ConfigError(
                f"need n_obstacles >= 1 and n_points >= 2, got {self.n_obstacles}, {self.n_points}"
            )
        p = np.asarray(self.mode_probabilities)
        if p.shape != (3,) or np.any(p <= 0):
            raise ConfigError(f"mode_probabilities must be 3 positive numbers, got {self.mode_probabilities}")

    @property
    def n_inputs(self) -> int:
        """Numbers per query: 2 per centre, then start and goal."""
        return 2 * self.n_obstacles + 4

    def split(self, queries: npt.ArrayLike) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Centres (m, n_obstacles, 2), starts (m, 2) and goals (m, 2) of queries (m, n_inputs)."""
        q = np.atleast_2d(finite_array("queries", queries))
        if q.ndim != 2 or q.shape[1] != self.n_inputs:
            raise ShapeError(f"obstacle queries must have shape (m, {self.n_inputs}), got {q.shape}")
        k = 2 * self.n_obstacles
        return q[:, :k].reshape(-1, self.n_obstacles, 2), q[:, k : k + 2], q[:, k + 2 :]

    def sample_queries(self, n: int, rng: SeedLike = None) -> np.ndarray:
        """(n, n_inputs) random tasks whose start and goal lie outside the drawn discs."""
        generator = as_generator(rng)
        rows: list[np.ndarray] = []
        while len(rows) < n:
            centres = generator.uniform(*self.centre_range, (n, self.n_obstacles, 2))
            ends = np.stack(
                [generator.uniform(*self.start_range, (n, 2)), generator.uniform(*self.goal_range, (n, 2))], 1
            )  # (n, 2, 2)
            gap = np.linalg.norm(ends[:, :, None] - centres[:, None], axis=-1).min(axis=(1, 2))
            keep = gap > self.radius + self.clearance
            rows.extend(
                np.hstack([centres[keep].reshape(-1, 2 * self.n_obstacles), ends[keep].reshape(-1, 4)])
            )
        return np.stack(rows[:n])

    def gaps(self, queries: npt.ArrayLike, trajectories: npt.ArrayLike) -> np.ndarray:
        """(m,) smallest distance of trajectories (m, n, 2) from a disc's edge (< 0: inside).

        One query (1, n_inputs) serves all m trajectories.
        """
        centres, _, _ = self.split(queries)
        y = np.asarray(trajectories, dtype=float)
        distance = np.linalg.norm(y[:, :, None, :] - centres[:, None], axis=-1)  # (m, n, n_obstacles)
        return np.asarray(distance.min(axis=(1, 2)) - self.radius)

    def collides(self, queries: npt.ArrayLike, trajectories: npt.ArrayLike) -> np.ndarray:
        """(m,) True where any point of a trajectory (m, n, 2) lies inside a disc."""
        return np.asarray(self.gaps(queries, trajectories) < 0.0)


@dataclass(frozen=True)
class ObstacleDemos:
    """Demonstrations of the seeded demonstrator, one per task.

    Attributes:
        queries: (M, n_inputs) tasks.
        trajectories: (M, n_points, 2) collision-free paths from start to goal.
        modes: (M,) chosen mode, -1 right, 0 direct, 1 left of the start-goal line.
        feasible: (M, 3) which of right / direct / left admitted a demonstration.
    """

    queries: np.ndarray
    trajectories: np.ndarray
    modes: np.ndarray
    feasible: np.ndarray

    def as_demos(self, duration: float = 1.0) -> list[tuple[np.ndarray, np.ndarray]]:
        """``(t, y)`` pairs for :meth:`vmp.VMP.demo_weights`, t over ``duration`` in [s]."""
        t = np.linspace(0.0, duration, self.trajectories.shape[1])
        return [(t, y) for y in self.trajectories]


def _candidate_offsets(n_points: int) -> tuple[np.ndarray, np.ndarray]:
    """Coefficients (c, 2) of a sin(pi s) + b sin(2 pi s) on a grid, and their offsets (c, n_points)."""
    a, b = np.meshgrid(np.arange(-9.0, 9.01, 0.5), np.arange(-4.0, 4.01, 0.5), indexing="ij")
    coefficients = np.stack([a.ravel(), b.ravel()], axis=1)
    s = np.linspace(0.0, 1.0, n_points)
    return coefficients, coefficients @ np.stack([np.sin(np.pi * s), np.sin(2 * np.pi * s)])


def make_demos(world: ObstacleWorld, n: int, rng: SeedLike = None) -> ObstacleDemos:
    """``n`` random tasks with one collision-free demonstration each (tasks without any are redrawn).

    Args:
        world: Geometry and habits.
        n: Number of demonstrations.
        rng: Seed or generator; the same seed gives the same demonstrations.
    """
    generator = as_generator(rng)
    coefficients, offsets = _candidate_offsets(world.n_points)  # (c, 2), (c, n)
    labels = np.where(
        np.abs(coefficients[:, 0]) <= world.direct_limit, 0, np.sign(coefficients[:, 0])
    ).astype(int)
    cost = 0.5 * (coefficients**2).sum(axis=1)  # integral of d(s)^2 over s
    s = np.linspace(0.0, 1.0, world.n_points)[None, :, None]
    queries: list[np.ndarray] = []
    paths: list[np.ndarray] = []
    modes: list[int] = []
    feasible: list[np.ndarray] = []
    while len(queries) < n:
        query = world.sample_queries(1, generator)
        _, start, goal = world.split(query)
        direction = (goal - start)[0] / np.linalg.norm(goal - start)
        normal = np.array([-direction[1], direction[0]])  # left of the start-goal line
        candidates = start + (goal - start) * s + offsets[:, :, None] * normal  # (c, n, 2)
        gap = world.gaps(query, candidates)  # (c,)
        ok = (gap >= world.clearance) & (np.abs(candidates).max(axis=(1, 2)) <= world.workspace)
        modes_ok = np.array([ok[labels == label].any() for label in (-1, 0, 1)])
        if not modes_ok.any():
            continue
        p = np.asarray(world.mode_probabilities) * modes_ok
        mode = int(generator.choice(3, p=p / p.sum())) - 1
        pool = np.flatnonzero(ok & (labels == mode))
        wide = np.minimum(gap[pool], world.preferred_gap)
        pool = pool[wide >= wide.max() - 0.25]  # as wide a berth as preferred, where possible
        near = pool[cost[pool] <= 1.2 * cost[pool].min() + 0.5]  # then the least-detour paths
        queries.append(query[0])
        paths.append(candidates[generator.choice(near)])
        modes.append(mode)
        feasible.append(modes_ok)
    return ObstacleDemos(np.stack(queries), np.stack(paths), np.array(modes), np.stack(feasible))


class ObstacleCheck:
    """Success check of the task for a line-elementary VMP, batched (a ``SuccessCheck``).

    Args:
        vmp: The VMP whose weights the generalizer predicts ("linear" elementary, 2 dims).
        world: Task geometry.
    """

    def __init__(self, vmp: VMP, world: ObstacleWorld) -> None:
        if vmp.n_dims != 2:
            raise ConfigError(f"the obstacle task is planar: the VMP needs 2 dims, got {vmp.n_dims}")
        self.vmp, self.world = vmp, world

    def trajectories(self, queries: npt.ArrayLike, weights: npt.ArrayLike) -> np.ndarray:
        """(m, n_points, 2) trajectories for queries (m, n_inputs) and weights (m, 2 * n_kernels)."""
        _, starts, goals = self.world.split(queries)
        return line_trajectories(self.vmp, starts, goals, weights, self.world.n_points)

    def __call__(self, queries: np.ndarray, weights: np.ndarray) -> np.ndarray:
        """(m,) True where the trajectory joins start and goal inside the workspace, entering no disc."""
        y = self.trajectories(queries, weights)
        inside = np.abs(y).max(axis=(1, 2)) <= self.world.workspace
        return np.asarray(inside & ~self.world.collides(queries, y))
