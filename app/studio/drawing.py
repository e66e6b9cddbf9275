"""What the 3D studio draws for a skill, computed from the service (pure data, no viser).

A skill's values become world positions: a task-space skill's poses give their first three
columns, a 2-D position skill (the hit-ball hand path) lies at :data:`PATH_HEIGHT`, a 3-D one is
drawn as it is, and other dimensions are not drawn in 3D (only plotted). :func:`skill_drawing`
collects the mean, the +-2 std band (a tube mesh about the mean, :func:`band_tube`), samples and
the draggable handles: start (phase 1), goal (phase 0) and one per stored via-point in between,
named ``via_0``, ``via_1``, ... from phase 1 to 0 (indices, not database ids, so a node keeps its
name while the points around it change).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import numpy.typing as npt

from app.service.skills import Skills
from app.service.views import DepartureView, ViaPointView

#: Height in [m] of the path of a 2-D position skill (the hit-ball hand height; table at 0.75 m).
PATH_HEIGHT = 0.845
#: Height in [m] of the hit-ball table top, where task-parameter markers lie.
TABLE_HEIGHT = 0.75
#: The band is the mean +- this many standard deviations.
BAND_SIGMAS = 2.0
#: Phases at which a skill is drawn (1 to 0 in steps of 0.01, so phases like 0.5 lie on the grid).
N_STEPS = 101
#: Samples drawn when "Show samples" is on.
N_SAMPLES = 5

_IDENTITY = np.array([1.0, 0.0, 0.0, 0.0])


def drawable(kind: str, n_dims: int) -> bool:
    """Whether a skill of this kind and dimension has a 3-D path (and gizmos)."""
    return kind == "taskspace" or n_dims in (2, 3)


def to_points(values: npt.ArrayLike, kind: str, height: float = PATH_HEIGHT) -> np.ndarray | None:
    """(n, 3) world positions of (n, d) skill values, or None when they have no 3-D path."""
    array = np.asarray(values, dtype=float)
    if array.ndim != 2:
        raise ValueError(f"values must be (n, d), got shape {array.shape}")
    if kind == "taskspace" or array.shape[1] == 3:
        return np.ascontiguousarray(array[:, :3])
    if array.shape[1] == 2:
        return np.column_stack([array, np.full(len(array), height)])
    return None


def path_tangents(points: np.ndarray) -> np.ndarray:
    """(n, 3) unit tangents of a path of (n, 3) points (central differences).

    Where the path stands still (the ends of a motion that starts and stops at rest), a step takes
    the tangent of the nearest moving step; a path that never moves gets +z everywhere.
    """
    tangents = np.gradient(points, axis=0) if len(points) > 1 else np.zeros_like(points)
    norms = np.linalg.norm(tangents, axis=1)
    moving = np.flatnonzero(norms > 1e-12)
    if len(moving) == 0:
        return np.tile([0.0, 0.0, 1.0], (len(points), 1))
    nearest = moving[np.abs(np.arange(len(points))[:, None] - moving[None, :]).argmin(axis=1)]
    return tangents[nearest] / norms[nearest, None]


def normal_std(tangents: np.ndarray, std: np.ndarray) -> np.ndarray:
    """(n,) largest standard deviation across the path at each step, in [m].

    The skill gives a standard deviation per axis (no covariance), so the variance along a unit
    direction u is sum_i u_i^2 std_i^2; this is its largest value over the directions normal to
    the tangent (the largest eigenvalue of P diag(std^2) P, P = I - t t^T), square-rooted. Spread
    along the path does not widen the tube.

    Args:
        tangents: (n, 3) unit tangents. std: (n, d) per-axis std, d <= 3 (first three columns
            used; missing axes, such as z of a 2-D path, have none).
    """
    variance = np.zeros((len(tangents), 3))
    columns = min(3, std.shape[1])
    variance[:, :columns] = np.square(std[:, :columns])
    projector = np.eye(3) - tangents[:, :, None] * tangents[:, None, :]  # (n, 3, 3)
    spread = projector @ (variance[:, :, None] * projector)  # P D P, (n, 3, 3)
    return np.sqrt(np.clip(np.linalg.eigvalsh(spread)[:, -1], 0.0, None))


@dataclass(frozen=True)
class Tube:
    """A tube mesh around a path: ring ``i`` is a circle of ``radii[i]`` about ``centres[i]``.

    Attributes:
        vertices: (n * k, 3) ring points in [m], ring by ring, k per ring.
        faces: (2 (n - 1) k, 3) triangles (vertex indices) joining consecutive rings.
        centres: (n, 3) ring centres. radii: (n,) ring radii in [m].
    """

    vertices: np.ndarray
    faces: np.ndarray
    centres: np.ndarray
    radii: np.ndarray


def tube(centres: np.ndarray, radii: np.ndarray, n_sides: int = 16) -> Tube:
    """A tube of ``n_sides``-gon rings normal to the path, framed by parallel transport (no twist)."""
    centres = np.asarray(centres, dtype=float)
    radii = np.asarray(radii, dtype=float)
    tangents = path_tangents(centres)
    normals = np.zeros_like(centres)
    normal = np.cross(tangents[0], np.eye(3)[np.argmin(np.abs(tangents[0]))])
    for i, tangent in enumerate(tangents):
        normal = normal - (normal @ tangent) * tangent  # carried over from the previous ring
        if np.linalg.norm(normal) < 1e-9:  # the path turned back on itself
            normal = np.cross(tangent, np.eye(3)[np.argmin(np.abs(tangent))])
        normal /= np.linalg.norm(normal)
        normals[i] = normal
    binormals = np.cross(tangents, normals)
    angle = 2.0 * np.pi * np.arange(n_sides) / n_sides
    ring = np.cos(angle)[None, :, None] * normals[:, None] + np.sin(angle)[None, :, None] * binormals[:, None]
    vertices = (centres[:, None] + radii[:, None, None] * ring).reshape(-1, 3)  # (n k, 3)
    first = np.arange(len(centres) - 1)[:, None] * n_sides
    side = np.arange(n_sides)[None, :]
    a, b = first + side, first + (side + 1) % n_sides  # ring i
    c, d = a + n_sides, b + n_sides  # ring i + 1
    faces = np.concatenate([np.stack([a, b, d], -1), np.stack([a, d, c], -1)], axis=1).reshape(-1, 3)
    return Tube(vertices, faces.astype(np.uint32), centres, radii)


def band_tube(mean: np.ndarray, std: np.ndarray, sigmas: float = BAND_SIGMAS) -> Tube:
    """The uncertainty band: a tube of radius ``sigmas`` times :func:`normal_std` about the mean.

    Args:
        mean: (n, 3) drawn mean positions in [m]. std: (n, d) per-axis std of the positions.
    """
    return tube(mean, sigmas * normal_std(path_tangents(mean), std))


def drag_value(kind: str, n_dims: int, position: npt.ArrayLike) -> tuple[float, ...]:
    """The via-point position a gizmo at world ``position`` (3,) stands for ((x, y) for 2-D skills)."""
    p = np.asarray(position, dtype=float)
    dims = 3 if kind == "taskspace" else n_dims
    return tuple(float(v) for v in p[:dims])


@dataclass(frozen=True)
class Handle:
    """A draggable point of a skill.

    Attributes:
        key: "start", "goal" or "via_<k>" (k-th stored via-point strictly between, from phase 1).
        phase: Its phase (1 = start, 0 = goal).
        position: (3,) world position.
        wxyz: (4,) orientation (identity for position skills).
        record: The stored via-point at this phase, or None.
    """

    key: str
    phase: float
    position: np.ndarray
    wxyz: np.ndarray
    record: ViaPointView | None = None


@dataclass(frozen=True)
class SkillDrawing:
    """Everything drawn for one skill; ``mean``/``band``/``samples`` are None/empty if not drawable.

    ``band`` is the tube of :func:`band_tube` about ``mean``; ``can_undo``/``can_redo`` say whether
    the skill's via-point history has a step back or forward; ``departure`` how far its
    via-points bend it from its demonstrations.
    """

    skill_id: int
    name: str
    kind: str
    n_dims: int
    duration: float
    phase: np.ndarray
    values: np.ndarray
    mean: np.ndarray | None
    band: Tube | None
    samples: list[np.ndarray] = field(default_factory=list)
    handles: list[Handle] = field(default_factory=list)
    via_points: list[ViaPointView] = field(default_factory=list)
    can_undo: bool = False
    can_redo: bool = False
    departure: DepartureView | None = None

    def index(self, phase: float) -> int:
        """Index of the drawn step nearest to ``phase``."""
        return int(np.argmin(np.abs(self.phase - phase)))


def skill_drawing(skills: Skills, skill_id: int, n_steps: int = N_STEPS, n_samples: int = 0) -> SkillDrawing:
    """The drawing of a fitted skill (ConflictError from the service if it is not fitted)."""
    info = skills.get(skill_id)
    kind, n_dims = info.kind, info.config.n_dims
    trajectory = skills.generate(skill_id, n_steps=n_steps, n_samples=n_samples, seed=0)
    phase, values = trajectory.phase, trajectory.mean
    records = skills.via_points(skill_id)
    mean = to_points(values, kind) if drawable(kind, n_dims) else None
    band = samples = None
    handles: list[Handle] = []
    if mean is not None:
        band = band_tube(mean, trajectory.std)
        samples = [to_points(s, kind) for s in trajectory.samples]
        stored = {
            float(x): np.asarray(v, dtype=float) for x, v in skills.end_points(skill_id)
        }  # every constrained phase, free parts filled from the mean
        by_phase = {float(r.phase): r for r in records}

        def handle(key: str, x: float, fallback: np.ndarray) -> Handle:
            value = stored.get(x, fallback)
            point = to_points(value[None], kind)
            assert point is not None
            wxyz = value[3:7] if kind == "taskspace" else _IDENTITY
            return Handle(key, x, point[0], np.array(wxyz, dtype=float), by_phase.get(x))

        handles.append(handle("start", 1.0, values[0]))
        inner = sorted((r for r in records if 0.0 < r.phase < 1.0), key=lambda r: -r.phase)
        for k, record in enumerate(inner):
            x = float(record.phase)
            handles.append(handle(f"via_{k}", x, values[int(np.argmin(np.abs(phase - x)))]))
        handles.append(handle("goal", 0.0, values[-1]))
    return SkillDrawing(
        skill_id=skill_id,
        name=info.name,
        kind=kind,
        n_dims=n_dims,
        duration=float(info.duration or 0.0),
        phase=phase,
        values=values,
        mean=mean,
        band=band,
        samples=[s for s in samples or [] if s is not None],
        handles=handles,
        via_points=sorted(records, key=lambda r: -r.phase),
        can_undo=info.can_undo,
        can_redo=info.can_redo,
        departure=trajectory.departure,
    )
